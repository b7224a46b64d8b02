"""Operators ``ffmip.apply_to_materials`` and ``ffmip.remove_from_materials``:
show a bake in the scene's materials through the Footprint Texture node
(``ffmip.blender.materials``), and take it out again.

Each setting left empty comes from the scene's ffmip settings
(``scene.ffmip``: image, camera, output folder) where the add-on's panel
made them, else from the scene (its camera, ``//ffmip/``).
"""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty

DEFAULT_OUT = "//ffmip/"


def _setting(context, name):
    settings = getattr(context.scene, "ffmip", None)
    return getattr(settings, name, None) if settings is not None else None


def _name(value):
    return value.name if isinstance(value, bpy.types.ID) else (value or None)


class FFMIP_OT_apply_to_materials(bpy.types.Operator):
    """Show the bake in the materials that use the texture: insert the Footprint Texture node, the baked images and a switch to the original"""

    bl_idname = "ffmip.apply_to_materials"
    bl_label = "Apply to Materials"
    bl_options = {"REGISTER", "UNDO"}

    out: StringProperty(name="Bake Folder", subtype="DIR_PATH", default="",
                        description="Folder with <mode>/frame_NNNN.exr; empty: the scene's ffmip output folder, else //ffmip/")
    image: StringProperty(name="Image", default="", description="The texture whose Image Texture nodes get the bake; empty: the scene's ffmip image")
    camera: StringProperty(name="Camera", default="", description="The bake camera; empty: the scene's ffmip camera, else the scene camera")
    modes: StringProperty(name="Modes", default="", description="Comma-separated modes to insert; empty: every mode in the bake folder")
    lookup: EnumProperty(
        name="Lookup",
        items=[("SCREEN", "Screen", "Window coordinates: exact when rendering through the bake camera"),
               ("CAMERA", "Camera", "Re-projection through the bake camera: also right in reflections and from other cameras")],
        default="SCREEN",
    )
    show: StringProperty(name="Show", default="", description="'original' or a mode to render; empty: the first mode")
    set_filter_width: BoolProperty(
        name="Exact Pixel Filter", default=True,
        description="Set Cycles' pixel filter width to 0.01 px so each pixel shows its bake texel exactly "
                    "(the default 1.5 px blends neighbouring texels); Remove restores the old width",
    )

    def execute(self, context):
        from ...blender import materials
        from ...errors import Error

        scene = context.scene
        image = self.image or _name(_setting(context, "image"))
        if not image:
            self.report({"ERROR"}, "No image: pick the texture in the ffmip panel or pass image=")
            return {"CANCELLED"}
        try:
            done = materials.apply(
                scene,
                out=self.out or _setting(context, "output_dir") or DEFAULT_OUT,
                image=image,
                camera=self.camera or _name(_setting(context, "camera")) or None,
                modes=self.modes or None,
                lookup=self.lookup,
                show=self.show or None,
            )
        except Error as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        for note in done.notes:
            self.report({"WARNING"}, note)
        for name, reason in done.skipped:
            self.report({"WARNING"}, f"Material {name!r} left alone: {reason}")
        if not done.materials:
            self.report({"ERROR"}, f"No material shows {image!r} through an Image Texture's Color; nothing applied")
            return {"CANCELLED"}
        if self.set_filter_width:
            self.report({"INFO"}, materials.set_exact_filter(scene))
        elif (note := materials.filter_note(scene)) is not None:
            self.report({"WARNING"}, note)
        self.report({"INFO"}, f"Bake ({', '.join(done.images)}) applied to {len(done.materials)} material(s): "
                              f"{', '.join(done.materials)}; {self.lookup.lower()} lookup")
        return {"FINISHED"}


class FFMIP_OT_remove_from_materials(bpy.types.Operator):
    """Take the bake out of every material: delete ffmip's nodes and re-link the original textures exactly as before"""

    bl_idname = "ffmip.remove_from_materials"
    bl_label = "Remove from Materials"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        from ...blender import materials

        names = materials.remove()
        note = materials.restore_filter(context.scene)
        if note:
            self.report({"INFO"}, note)
        self.report({"INFO"}, f"Removed the bake from {len(names)} material(s)" + (f": {', '.join(names)}" if names else ""))
        return {"FINISHED"}


classes = (FFMIP_OT_apply_to_materials, FFMIP_OT_remove_from_materials)
