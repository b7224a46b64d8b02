"""``ffmip.open_report``: opens the report (``python -m ffmip report``) in
the web browser: ``index.html`` of the folder the add-on preferences name,
else the report shipped inside the extension (``tools/package.py`` copies
the repository's ``docs/report`` into the zip, where it was made)."""

from __future__ import annotations

import sys
from pathlib import Path

import bpy

from .. import preferences

#: What the disabled button's tooltip says.
HOW_TO_MAKE = ("No report yet: make one with `python -m ffmip report --out DIR` (bpy, matplotlib, flip-evaluator) "
               "and choose DIR in the add-on preferences (Report folder)")


#: Where tools/package.py puts the report inside the extension's folder.
SHIPPED = Path("docs", "report", "index.html")


def extension_folder() -> Path | None:
    """The folder of the module the preferences are registered under: the
    extension's (``bl_ext.<repo>.ffmip``), or ``ffmip``'s own where the
    add-on was registered without an extension; None if it is not loaded."""
    module = sys.modules.get(preferences.FFMIP_Preferences.bl_idname)
    file = getattr(module, "__file__", None)
    return Path(file).parent if file else None


def report_index(context) -> Path | None:
    """The index.html to open: the preferences' Report folder's, else the
    one shipped in the extension; None when that file does not exist."""
    chosen = preferences.get(context).report_dir
    if chosen:
        path = Path(bpy.path.abspath(chosen)) / "index.html"
    else:
        folder = extension_folder()
        path = folder / SHIPPED if folder is not None else None
    return path if path is not None and path.is_file() else None


def open_url(url: str) -> None:
    """Opens ``url`` in the web browser (Blender's own ``wm.url_open``)."""
    bpy.ops.wm.url_open(url=url)


class FFMIP_OT_open_report(bpy.types.Operator):
    """Open the speed-against-error report (every mode and peer measured) in the web browser"""

    bl_idname = "ffmip.open_report"
    bl_label = "Open Report"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        if report_index(context) is None:
            cls.poll_message_set(HOW_TO_MAKE)
            return False
        return True

    def execute(self, context):
        path = report_index(context)
        if path is None:
            self.report({"ERROR"}, HOW_TO_MAKE)
            return {"CANCELLED"}
        open_url(path.resolve().as_uri())
        return {"FINISHED"}


classes = (FFMIP_OT_open_report,)
