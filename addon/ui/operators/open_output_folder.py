"""``ffmip.open_output_folder``: shows the bake's output folder in the
system's file browser."""

from __future__ import annotations

import os

import bpy

from ...errors import BakeError


def open_folder(path: str) -> None:
    """Opens ``path`` in the file browser (Blender's own ``wm.path_open``)."""
    bpy.ops.wm.path_open(filepath=path)


class FFMIP_OT_open_output_folder(bpy.types.Operator):
    """Open the bake's output folder in the file browser"""

    bl_idname = "ffmip.open_output_folder"
    bl_label = "Open Output Folder"
    bl_options = {"REGISTER"}

    def execute(self, context):
        try:
            path = context.scene.ffmip.output_path()
        except BakeError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if not os.path.isdir(path):
            self.report({"ERROR"}, f"the output folder {path} does not exist yet: bake first")
            return {"CANCELLED"}
        open_folder(path)
        return {"FINISHED"}


classes = (FFMIP_OT_open_output_folder,)
