"""The add-on preferences: worker threads, the table cache folder, the
modes a new bake uses by default and the report folder Open Report opens.

``FFMIP_Preferences.bl_idname`` is set by ``ffmip.ui.register()`` to the
extension's package (Blender looks the preferences up by it).
"""

from __future__ import annotations

from types import SimpleNamespace

import bpy
from bpy.props import EnumProperty, IntProperty, StringProperty

from .. import api
from ..cache import set_cache_directory

DEFAULT_MODES = ("trilinear", "ffm", "ffm_adaptive", "reference")
MODE_ITEMS = [(m, m, "") for m in api.MODES]

# What get() answers where the add-on is registered without being enabled as
# an extension (a plain ``import ffmip`` and ``ffmip.ui.register()``): the defaults.
_DEFAULTS = SimpleNamespace(threads=0, cache_dir="", default_modes=set(DEFAULT_MODES), report_dir="")


def get(context):
    """The add-on's preferences (or the defaults when it is not enabled as an add-on)."""
    addon = context.preferences.addons.get(FFMIP_Preferences.bl_idname)
    return addon.preferences if addon is not None and addon.preferences is not None else _DEFAULTS


def cache_directory(context) -> str:
    """The table cache folder: the preferences' own, else the extension's user folder."""
    chosen = get(context).cache_dir
    if chosen:
        return bpy.path.abspath(chosen)
    return bpy.utils.extension_path_user(FFMIP_Preferences.bl_idname, path="cache", create=True)


def apply_cache_directory(context) -> None:
    """Points ffmip's table cache at :func:`cache_directory`."""
    set_cache_directory(cache_directory(context))


def _cache_dir_changed(_prefs, context) -> None:
    apply_cache_directory(context)


class FFMIP_Preferences(bpy.types.AddonPreferences):
    bl_idname = "ffmip"  # replaced by register() with the extension's package

    threads: IntProperty(name="Threads", default=0, min=0, max=1024,
                         description="Worker threads for filtering and footprints; 0 = all cores "
                                     "(the results do not depend on it)")
    cache_dir: StringProperty(name="Table cache folder", subtype="DIR_PATH", default="", update=_cache_dir_changed,
                              description="Where FFM's weighting tables are kept between sessions; "
                                          "empty: the extension's user folder")
    default_modes: EnumProperty(name="Default modes", options={"ENUM_FLAG"}, items=MODE_ITEMS,
                                default=set(DEFAULT_MODES), description="The modes a bake uses unless its scene chooses")
    report_dir: StringProperty(name="Report folder", subtype="DIR_PATH", default="",
                               description="A folder written by python -m ffmip report, which Open Report opens; "
                                           "empty: the report shipped with the extension")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "threads")
        layout.prop(self, "cache_dir")
        layout.prop(self, "default_modes")
        layout.prop(self, "report_dir")


classes = (FFMIP_Preferences,)
