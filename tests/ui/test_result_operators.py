"""The operators that use a finished bake, through bpy.ops: Compare in
Compositor, Render Comparison Sheet and Write Farm Job."""

import json

import pytest
from conftest import require

bpy = require("bpy")
require("OpenImageIO")

import ffmip
from ffmip import farm
from ffmip.blender import compositor


@pytest.fixture
def baked(board, tmp_path):
    """The board scene, saved, baked by the Bake operator with the reference too."""
    scene = board
    scene.ffmip.modes = {"trilinear", "ffm", "reference"}
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "board.blend"))
    assert bpy.ops.ffmip.bake() == {"FINISHED"}
    return scene, tmp_path / "out"


def test_compare_in_compositor_writes_every_panel(baked):
    scene, out = baked
    assert bpy.ops.ffmip.compare_in_compositor(mode_a="trilinear", mode_b="ffm") == {"FINISHED"}
    panels = sorted(p.parent.name for p in (out / "compare").glob("*/frame_0001.exr"))
    assert panels == sorted(["ffm", "trilinear", "heat_ffm", "heat_trilinear", "ab_trilinear_ffm", "sheet"])
    assert bpy.data.scenes[compositor.SCENE_NAME].get(compositor.OWNED)
    assert bpy.context.scene == scene  # the user stays in their scene
    with pytest.raises(RuntimeError, match="A/B split"):
        bpy.ops.ffmip.compare_in_compositor(mode_a="ewa")


def test_render_comparison_sheet_writes_the_sheet(baked):
    _, out = baked
    assert bpy.ops.ffmip.render_comparison_sheet(crops=1, crop_size=8) == {"FINISHED"}
    summary = json.loads((out / "sheet" / "sheet.json").read_text())
    assert [p["mode"] for p in summary["frames"][0]["panels"]] == ["ffm", "trilinear", "reference"]
    assert (out / "sheet" / "frame_0001.png").is_file()


def test_write_farm_job_carries_the_panel_settings(baked):
    scene, out = baked
    s = scene.ffmip
    s.use_frame_range, s.frame_start, s.frame_end = True, 1, 5
    s.M, s.two_windows, s.isotropy_limit = "32", False, 4.0
    bpy.ops.wm.save_mainfile()  # the farm opens the file as saved
    assert bpy.ops.ffmip.write_farm_job(chunk=2) == {"FINISHED"}
    template = json.loads((out / "farm-job" / "template.json").read_text())
    assert template["steps"][0]["parameterSpace"]["taskParameterDefinitions"][0]["range"] == ["1-2", "3-4", "5-5"]
    script = template["steps"][0]["script"]["embeddedFiles"][0]["data"]
    for arg in ("--image checkerboard", "--modes trilinear,ffm,reference", "--M 32", "--no-two-windows",
                "--isotropy-limit 4.0"):
        assert arg in script
    assert "--snapping" not in script  # defaults stay the bake's own


def test_write_farm_job_needs_a_saved_file(board, tmp_path):
    with pytest.raises(RuntimeError, match="save the .blend first"):
        bpy.ops.ffmip.write_farm_job()
    assert not (tmp_path / "out").exists()


def test_bake_arguments_leave_defaults_out():
    args = farm.bake_arguments(image="tex", modes=["ffm"], options=ffmip.FilterOptions().to_dict())
    assert args == ["--image", "tex", "--modes", "ffm"]
    args = farm.bake_arguments(image="tex", modes=["ffm", "ewa"], camera="Cam", objects=["a", "b"], wrap="mirror",
                               options=dict(M=8, two_windows=False, threads=3))
    assert args == ["--image", "tex", "--modes", "ffm,ewa", "--camera", "Cam", "--wrap", "mirror",
                    "--objects", "a,b", "--M", "8", "--no-two-windows"]
