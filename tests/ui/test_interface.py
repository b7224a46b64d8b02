"""The panels' poll() and draw() with a stand-in layout that records calls."""

from types import SimpleNamespace

import pytest
from conftest import require

bpy = require("bpy")

from ffmip.ui import interface, properties


class Layout:
    """Records prop/operator/progress/label calls of itself and every
    column or row it hands out; attributes (enabled, ...) are accepted."""

    def __init__(self, calls=None, enabled=True):
        self.calls = [] if calls is None else calls
        self.enabled = enabled

    def column(self, **_):
        return Layout(self.calls)

    row = column

    def separator(self, **_):
        pass

    def prop(self, data, name, **kw):
        self.calls.append(("prop", name, self.enabled))

    def operator(self, idname, **kw):
        self.calls.append(("operator", idname))

    def progress(self, **kw):
        self.calls.append(("progress", kw["factor"], kw["text"]))

    def label(self, **kw):
        self.calls.append(("label", kw.get("text")))


def _draw(panel, context):
    layout = Layout()
    panel.draw(SimpleNamespace(layout=layout), context)
    return layout.calls


def test_render_panel_draws_every_setting(ui):
    ctx = bpy.context
    calls = _draw(interface.FFMIP_PT_render, ctx)
    props = [c[1] for c in calls if c[0] == "prop"]
    for name in ("image", "targets", "uv_map", "camera", "use_default_modes", "modes", "M", "snapping", "wrap",
                 "use_frame_range", "frame_start", "frame_end", "output_dir"):
        assert name in props
    assert "collection" not in props
    assert ("prop", "modes", False) in calls and ("prop", "frame_start", False) in calls  # greyed out by default
    assert [c for c in calls if c[0] == "operator"] == [("operator", "ffmip.bake"), ("operator", "ffmip.open_output_folder")]
    advanced = [c[1] for c in _draw(interface.FFMIP_PT_render_advanced, ctx) if c[0] == "prop"]
    # Every filter option is in one of the two panels, once.
    shown = [p for p in props if p in properties.OPTION_NAMES] + advanced
    assert sorted(shown) == sorted(properties.OPTION_NAMES) and len(set(shown)) == len(shown)
    s = ctx.scene.ffmip
    s.targets, s.use_default_modes, s.use_frame_range = "COLLECTION", False, True
    calls = _draw(interface.FFMIP_PT_render, ctx)
    assert ("prop", "collection", True) in calls and ("prop", "modes", True) in calls
    assert ("prop", "frame_end", True) in calls


@pytest.mark.parametrize("panel", ["FFMIP_PT_render_results", "FFMIP_PT_shader_editor_results"])
def test_results_panel_offers_every_operator_on_a_bake(ui, panel):
    ops = [c[1] for c in _draw(getattr(interface, panel), bpy.context) if c[0] == "operator"]
    assert ops == ["ffmip.apply_to_materials", "ffmip.remove_from_materials", "ffmip.compare_in_compositor",
                   "ffmip.render_comparison_sheet", "ffmip.write_farm_job", "ffmip.open_report"]
    for idname in ops:  # each is registered
        category, name = idname.split(".")
        assert hasattr(getattr(bpy.ops, category), name) and getattr(getattr(bpy.ops, category), name).idname()


def test_panel_shows_progress_while_a_bake_runs(ui):
    progress = bpy.context.window_manager.ffmip_progress
    progress.running, progress.factor, progress.text = True, 0.25, "ffmip bake 1/4: frame 1: footprints done"
    try:
        calls = _draw(interface.FFMIP_PT_shader_editor, bpy.context)
        assert ("progress", 0.25, "ffmip bake 1/4: frame 1: footprints done") in calls
        assert ("operator", "ffmip.bake") not in calls
        assert not bpy.ops.ffmip.bake.poll()  # one bake at a time
    finally:
        progress.running = False
    assert bpy.ops.ffmip.bake.poll()


def test_shader_editor_tab_only_for_shader_trees(ui):
    for tree_type, shown in (("ShaderNodeTree", True), ("GeometryNodeTree", False), (None, False)):
        ctx = SimpleNamespace(space_data=SimpleNamespace(tree_type=tree_type) if tree_type else None)
        assert interface.FFMIP_PT_shader_editor.poll(ctx) is shown
    assert interface.FFMIP_PT_render.bl_context == "render" and interface.FFMIP_PT_shader_editor.bl_category == "ffmip"
