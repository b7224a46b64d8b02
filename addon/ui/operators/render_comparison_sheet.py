"""``ffmip.render_comparison_sheet``: assembles the contact sheets of the
scene's bake (``ffmip.sheet``) into ``<output>/sheet/``."""

from __future__ import annotations

from pathlib import Path

import bpy

from ...errors import Error


class FFMIP_OT_render_comparison_sheet(bpy.types.Operator):
    """Assemble labelled contact sheets of the baked modes (mode, M, ms per frame, error against the reference, zoomed crops where they differ most), and an animated GIF for a frame range"""

    bl_idname = "ffmip.render_comparison_sheet"
    bl_label = "Render Comparison Sheet"
    bl_options = {"REGISTER"}

    crops: bpy.props.IntProperty(name="Crops", default=2, min=0, max=8, description="Zoomed crops per panel")
    crop_size: bpy.props.IntProperty(name="Crop Size", default=24, min=4, max=256,
                                     description="A crop's side in bake pixels")

    def execute(self, context):
        from ... import sheet

        try:
            bake_dir = Path(context.scene.ffmip.output_path())
            summary = sheet.contact_sheet(bake_dir, bake_dir / "sheet", crops=self.crops, crop_size=self.crop_size)
        except Error as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        n = len(summary["frames"])
        self.report({"INFO"}, f"wrote {n} sheet{'s' if n != 1 else ''} to {bake_dir / 'sheet'}")
        return {"FINISHED"}


classes = (FFMIP_OT_render_comparison_sheet,)
