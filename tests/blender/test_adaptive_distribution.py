"""ffm_adaptive's defaults against the paper's Fig. 9 distribution, on the
demo's checkerboard view (benchmarks/adaptive_policy.py sweeps it at full
size; 200 x 200 pixels keep its fractions to within 0.3 points)."""

from __future__ import annotations

import pytest
from conftest import require

bpy = require("bpy")

import ffmip  # noqa: E402
from ffmip import bake, synthetic  # noqa: E402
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
