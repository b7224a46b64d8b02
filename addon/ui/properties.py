"""The add-on's properties: the scene settings (``Scene.ffmip``, saved with
the .blend) and the bake's progress (``WindowManager.ffmip_progress``, for
the panel while a bake runs).

The filter options are generated from ``ffmip.FilterOptions``'s dataclass
fields (metadata "doc", "choices", "minimum", "maximum"), so every option the
core has shows in the panel with the core's own default and doc.
"""

from __future__ import annotations

import dataclasses

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from .. import api
from ..errors import BakeError
from ..options import FilterOptions
from . import preferences

# A path property that may start with "//" (the .blend's folder) says so from 4.5 on
# (5.x warns without it); 4.2's bpy.props knows no such option.
BLEND_RELATIVE = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (4, 5, 0) else set()

# Fields the scene settings leave out: the mode is per bake output, threads a preference.
NOT_SCENE_OPTIONS = ("mode", "threads")


def option_properties(options_cls) -> dict:
    """One bpy property per field of the dataclass ``options_cls`` (name ->
    property), with its default, doc and range: an enum for a field with
    "choices" (ints as their decimal names), else a bool, int or float
    property; fields in NOT_SCENE_OPTIONS are left out."""
    props = {}
    for f in dataclasses.fields(options_cls):
        if f.name in NOT_SCENE_OPTIONS:
            continue
        md, default = f.metadata, f.default
        name, doc = f.name.replace("_", " ").capitalize(), md.get("doc", "")
        if md.get("choices") is not None:
            items = [(str(c), str(c), "") for c in md["choices"]]
            props[f.name] = EnumProperty(name=name, description=doc, items=items, default=str(default))
        elif isinstance(default, bool):
            props[f.name] = BoolProperty(name=name, description=doc, default=default)
        elif isinstance(default, (int, float)):
            kind = IntProperty if isinstance(default, int) else FloatProperty
            bounds = {k: md[m] for k, m in (("min", "minimum"), ("max", "maximum")) if md.get(m) is not None}
            props[f.name] = kind(name=name, description=doc, default=default, **bounds)
        else:
            raise TypeError(f"FilterOptions.{f.name}: no panel property for a {type(default).__name__} field")
    return props


def option_values(settings, options_cls) -> dict:
    """The settings' values of ``options_cls``'s fields, in the fields' types
    (an enum of int choices back to its int)."""
    values = {}
    for f in dataclasses.fields(options_cls):
        if f.name in NOT_SCENE_OPTIONS:
            continue
        value = getattr(settings, f.name)
        choices = f.metadata.get("choices")
        if choices is not None:
            value = next(c for c in choices if str(c) == value)
        values[f.name] = value
    return values


def _is_camera(_settings, obj) -> bool:
    return obj.type == "CAMERA"


class FFMIP_SceneSettings(bpy.types.PropertyGroup):
    """What the ffmip panel bakes (``Scene.ffmip``)."""

    image: PointerProperty(name="Image", type=bpy.types.Image,
                           description="The texture to filter; the meshes whose materials use it are the default targets")
    targets: EnumProperty(name="Targets", default="IMAGE", description="The objects whose footprints are baked", items=[
        ("IMAGE", "Meshes using the image", "Every visible mesh whose material samples the image"),
        ("COLLECTION", "Collection", "The meshes of a collection (and its children)"),
    ])
    collection: PointerProperty(name="Collection", type=bpy.types.Collection,
                                description="The target objects, when Targets is Collection")
    uv_map: StringProperty(name="UV map", description="UV map name; empty: each mesh's active render UV map")
    camera: PointerProperty(name="Camera", type=bpy.types.Object, poll=_is_camera,
                            description="The bake camera; empty: the scene's camera")
    use_default_modes: BoolProperty(name="Default modes", default=True,
                                    description="Bake the modes chosen in the add-on preferences")
    modes: EnumProperty(name="Modes", options={"ENUM_FLAG"}, items=preferences.MODE_ITEMS, default=set(preferences.DEFAULT_MODES),
                        description="The filter modes to bake and compare")
    wrap: EnumProperty(name="Wrap", default="AUTO", description="How the texture continues past its edges", items=[
        ("AUTO", "From the material", "The Image Texture node's extension (Repeat, Extend, Clip)"),
        *((w, w.capitalize(), "") for w in api.WRAPS),
    ])
    use_frame_range: BoolProperty(name="Frame range", default=False,
                                  description="Bake a range of frames; off: the current frame")
    frame_start: IntProperty(name="Start", default=1, description="First frame of the range")
    frame_end: IntProperty(name="End", default=250, description="Last frame of the range (inclusive)")
    output_dir: StringProperty(name="Output folder", subtype="DIR_PATH", default="//ffmip/", options=BLEND_RELATIVE,
                               description="Where the bake goes (<folder>/<mode>/frame_NNNN.exr, .png, stats.json); "
                                           "// is the .blend's folder")

    def output_path(self) -> str:
        """The output folder as an absolute path; raises BakeError for a
        path relative to an unsaved .blend."""
        if self.output_dir.startswith("//") and not bpy.data.filepath:
            raise BakeError(f"the output folder {self.output_dir!r} is relative to the .blend: save the file first, "
                            "or choose an absolute folder")
        if not self.output_dir:
            raise BakeError("choose an output folder")
        return bpy.path.abspath(self.output_dir)

    def bake_modes(self, context) -> list[str]:
        modes = preferences.get(context).default_modes if self.use_default_modes else self.modes
        if not modes:
            raise BakeError("choose at least one mode to bake")
        return [m for m in api.MODES if m in modes]

    def bake_kwargs(self, context) -> dict:
        """The keyword arguments of ``ffmip.blender.bake.bake_scene`` (after
        the scene) for these settings. Raises BakeError for what the panel
        leaves incomplete."""
        if self.image is None:
            raise BakeError("choose the image to bake in the ffmip panel")
        if self.use_frame_range and self.frame_end < self.frame_start:
            raise BakeError(f"the frame range ends ({self.frame_end}) before it starts ({self.frame_start})")
        objects = None
        if self.targets == "COLLECTION":
            if self.collection is None:
                raise BakeError("choose the collection of target objects")
            objects = sorted(o.name for o in self.collection.all_objects if o.type == "MESH")
            if not objects:
                raise BakeError(f"collection {self.collection.name!r} has no mesh")
        kwargs = dict(
            out=self.output_path(),
            image=self.image,
            modes=self.bake_modes(context),
            frames=range(self.frame_start, self.frame_end + 1) if self.use_frame_range else None,
            camera=self.camera,
            objects=objects,
            uv_map=self.uv_map or None,
            wrap=None if self.wrap == "AUTO" else self.wrap,
            threads=preferences.get(context).threads,
        )
        kwargs.update(option_values(self, FilterOptions))
        return kwargs


_OPTION_PROPERTIES = option_properties(FilterOptions)
_clash = _OPTION_PROPERTIES.keys() & FFMIP_SceneSettings.__annotations__.keys()
if _clash:
    raise TypeError(f"FilterOptions fields {sorted(_clash)} clash with the scene settings' own properties")
FFMIP_SceneSettings.__annotations__.update(_OPTION_PROPERTIES)
# The filter options in the scene settings, in FilterOptions's order.
OPTION_NAMES = tuple(_OPTION_PROPERTIES)


class FFMIP_BakeProgress(bpy.types.PropertyGroup):
    """A running bake's progress (``WindowManager.ffmip_progress``), set by
    the Bake operator's timer and drawn by the panel."""

    running: BoolProperty(name="Running", default=False)
    factor: FloatProperty(name="Progress", min=0.0, max=1.0, subtype="FACTOR")
    text: StringProperty(name="Status")


classes = (FFMIP_SceneSettings, FFMIP_BakeProgress)


def attach() -> None:
    """Adds ``Scene.ffmip`` and ``WindowManager.ffmip_progress`` (after the classes are registered)."""
    bpy.types.Scene.ffmip = PointerProperty(type=FFMIP_SceneSettings)
    bpy.types.WindowManager.ffmip_progress = PointerProperty(type=FFMIP_BakeProgress)


def detach() -> None:
    for owner, name in ((bpy.types.Scene, "ffmip"), (bpy.types.WindowManager, "ffmip_progress")):
        if hasattr(owner, name):
            delattr(owner, name)
