"""ffm_adaptive's defaults against the paper's Fig. 9 distribution, on the
demo's checkerboard view (benchmarks/adaptive_policy.py sweeps it at full
size; 200 x 200 pixels keep its fractions to within 0.3 points), and its
preset="best" through the bake and the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import require

bpy = require("bpy")

import ffmip  # noqa: E402
from ffmip import bake, synthetic  # noqa: E402
from ffmip.blender import bake as blender_bake  # noqa: E402
from ffmip.blender import cli  # noqa: E402
from ffmip.blender import scene_footprints as fpm  # noqa: E402

# Fig. 9: 275,334 pixels; 246,678 trilinear, 28,656 FFM, 8,836 of those with two windows.
PAPER = {"trilinear": 246_678 / 275_334, "ffm": 28_656 / 275_334, "two_windows": 8_836 / 275_334}
# "Within a few percentage points": the tolerance per share, in points.
TOLERANCE = {"trilinear": 2.0, "ffm": 2.0, "two_windows": 1.5}


def test_defaults_give_the_papers_distribution(scenes):
    scene = scenes.checkerboard(size=200, texture=1024, squares=16)
    fp = fpm.footprints(scene)
    mip = ffmip.MipMap(synthetic.checkerboard(1024, 16))
    _, res, _ = bake.filter_view(mip, fp.quads, fp.mask, "ffm_adaptive")
    d = bake.view_stats(res, fp.mask, None, mode="ffm_adaptive", frame=1)["path_distribution"]
    f = d["fractions"]
    # the paper counts level 0's bilinear as trilinear, every other path as FFM
    got = {"trilinear": f["trilinear"] + f["bilinear"], "ffm": f["ffm"] + f["ffm_two_windows"] + f["other"],
           "two_windows": f["ffm_two_windows"]}
    for key, want in PAPER.items():
        assert 100 * got[key] == pytest.approx(100 * want, abs=TOLERANCE[key]), (key, got, d)


def test_the_bake_and_the_command_line_offer_the_best_preset(scenes, tmp_path):
    scene = scenes.checkerboard(size=48, texture=64, squares=8)
    blend = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    fields = dict(isotropy_limit=1.5, two_window_limit=16.0, snapping="midpoint", midline_width=1.0)
    explicit = blender_bake.bake_scene(scene, out=tmp_path / "explicit", image="checkerboard", modes=["ffm_adaptive"],
                                       timing=False, progress=False, **fields)
    assert cli.main(["bake", str(blend), "--image", "checkerboard", "--modes", "ffm_adaptive", "--preset", "best",
                     "--out", str(tmp_path / "preset"), "--no-timing", "--quiet"]) == 0
    st = json.loads((tmp_path / "preset" / "ffm_adaptive" / "stats.json").read_text())
    assert st["options"]["preset"] == "best"
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    again = blender_bake.bake_scene(bpy.context.scene, out=tmp_path / "again", image="checkerboard",
                                    modes=["ffm_adaptive"], preset="best", timing=False, progress=False)
    assert np.array_equal(again.last["ffm_adaptive"], explicit.last["ffm_adaptive"])
    default = blender_bake.bake_scene(bpy.context.scene, out=tmp_path / "default", image="checkerboard",
                                      modes=["ffm_adaptive"], timing=False, progress=False)
    assert not np.array_equal(default.last["ffm_adaptive"], explicit.last["ffm_adaptive"])
