"""``ffmip.compare_in_compositor``: builds the comparison scene for the
scene's bake (``ffmip.blender.compositor``) and renders its panels."""

from __future__ import annotations

from pathlib import Path

import bpy

from ...errors import BakeError, Error
from ...comparison import DEFAULT_HEAT_SCALE


def _modes(text: str) -> list[str]:
    return [m.strip() for m in text.split(",") if m.strip()]


class FFMIP_OT_compare_in_compositor(bpy.types.Operator):
    """Lay the baked modes side by side in a comparison scene's compositor, with heat maps against the reference and an A/B split, and write every panel"""

    bl_idname = "ffmip.compare_in_compositor"
    bl_label = "Compare in Compositor"
    bl_options = {"REGISTER", "UNDO"}

    modes: bpy.props.StringProperty(
        name="Modes", default="",
        description="Comma-separated modes to compare, in order (empty: every mode baked in the output folder)")
    reference: bpy.props.StringProperty(
        name="Reference", default="reference", description="The mode the heat maps measure against")
    mode_a: bpy.props.StringProperty(name="A", default="", description="Left side of the split (empty: the first mode)")
    mode_b: bpy.props.StringProperty(name="B", default="", description="Right side of the split (empty: the second mode)")
    heat_scale: bpy.props.FloatProperty(
        name="Heat Scale", default=DEFAULT_HEAT_SCALE, min=1e-3, soft_max=1000.0,
        description="Gain of the heat maps: a luminance difference of 1/scale shows white")
    render: bpy.props.BoolProperty(
        name="Render Panels", default=True,
        description="Render the comparison now and write every panel to <output>/compare/<panel>/frame_NNNN.exr")

    def execute(self, context):
        from ...blender import compositor

        scene = context.scene
        try:
            bake_dir = Path(scene.ffmip.output_path())
            modes = _modes(self.modes) or [m for m in compositor.baked_modes(bake_dir) if m != self.reference]
            if not modes:
                raise BakeError(f"no bakes in {bake_dir}: bake first")
            ab = (self.mode_a or modes[0], self.mode_b or (modes[1] if len(modes) > 1 else modes[0]))
            frame = scene.frame_current
            comparison_scene = compositor.build_comparison(
                bake_dir, modes, frame=frame, reference=self.reference, ab=ab, heat_scale=self.heat_scale)
            if self.render:
                result = compositor.render_comparison(comparison_scene, bake_dir / "compare", [frame])
        except Error as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if self.render:
            self.report({"INFO"}, f"wrote {len(result.panels)} panels to {bake_dir / 'compare'}; "
                                  f"the tree is in scene {comparison_scene.name!r}")
        else:
            self.report({"INFO"}, f"built the comparison in scene {comparison_scene.name!r}")
        return {"FINISHED"}


classes = (FFMIP_OT_compare_in_compositor,)
