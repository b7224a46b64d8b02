"""Every filter option reaches the bake and its stats.json, and a bake re-runs
from its stats.json (``--options-from``) with the same bytes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs the bpy module: pip install bpy")

import ffmip
from ffmip.blender import bake, cli, images
from ffmip.blender import scene_footprints as fpm


def _tree(root):
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_non_default_options_reach_the_bake_and_its_stats(scenes, tmp_path):
    scene = scenes.checkerboard(size=48, texture=64, squares=8)
    opts = ffmip.FilterOptions(isotropy_limit=6.0, midline_width=1.5, M=32, two_windows=False)
    res = bake.bake_scene(scene, out=tmp_path, image="checkerboard", modes=["ffm", "ffm_adaptive"], options=opts,
                          timing=False, progress=False)
    fp = fpm.footprints(scene)
    mip = ffmip.MipMap(images.image_texels(bpy.data.images["checkerboard"])[..., :3])
    for mode in ("ffm", "ffm_adaptive"):
        want = ffmip.filter(mip, fp.quads[fp.mask], opts, mode=mode)
        assert np.array_equal(res.last[mode][fp.mask, :3], want.colors), mode
        default = ffmip.filter(mip, fp.quads[fp.mask], mode)
        assert not np.array_equal(want.colors, default.colors), mode  # the options changed the result
        st = json.loads((tmp_path / mode / "stats.json").read_text())
        assert st["options"] == opts.replace(mode=mode).to_dict()
        assert (st["wrap"], st["uv_map"], st["mode"]) == ("repeat", None, mode)
    # FFM_MIDLINE pixels appear only with midline_width > 0
    assert res.stats["ffm"][0]["paths"].get("FFM_MIDLINE", 0) > 0
    # keyword fields override options= as in ffmip.filter
    kw = bake.bake_scene(scene, out=tmp_path / "kw", image="checkerboard", modes=["ffm"], options=opts, M=8,
                         timing=False, progress=False)
    assert json.loads((tmp_path / "kw" / "ffm" / "stats.json").read_text())["options"]["M"] == 8
    assert not np.array_equal(kw.last["ffm"], res.last["ffm"])
    with pytest.raises(ffmip.OptionValueError, match="isotropy_limit"):
        bake.bake_scene(scene, out=tmp_path / "bad", image="checkerboard", modes=["ffm"], isotropy_limit=0.0)
    assert not (tmp_path / "bad").exists()


def test_a_bake_reruns_from_its_stats(scenes, tmp_path):
    scenes.checkerboard(size=40, texture=64, squares=8)
    blend = tmp_path / "board.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    first = tmp_path / "first"
    cmd = [sys.executable, "-m", "ffmip", "bake", str(blend), "--image", "checkerboard", "--modes", "ffm_adaptive",
           "--isotropy-limit", "5", "--midline-width", "0.75", "--M", "8", "--wrap", "clamp", "--no-two-windows",
           "--out", str(first), "--no-timing", "--quiet"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    st = json.loads((first / "ffm_adaptive" / "stats.json").read_text())
    assert st["options"] == ffmip.FilterOptions(mode="ffm_adaptive", isotropy_limit=5.0, midline_width=0.75, M=8,
                                                two_windows=False).to_dict()
    assert st["wrap"] == "clamp"
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    again = tmp_path / "again"
    assert cli.main(["bake", "--image", "checkerboard", "--options-from", str(first / "ffm_adaptive" / "stats.json"),
                     "--out", str(again), "--no-timing", "--quiet"]) == 0
    assert _tree(again) == _tree(first)
    # a flag given beside --options-from overrides what it recorded
    other = tmp_path / "other"
    assert cli.main(["bake", "--image", "checkerboard", "--options-from", str(first / "ffm_adaptive" / "stats.json"),
                     "--M", "16", "--out", str(other), "--no-timing", "--quiet"]) == 0
    st = json.loads((other / "ffm_adaptive" / "stats.json").read_text())
    assert st["options"]["M"] == 16 and st["options"]["isotropy_limit"] == 5.0 and st["wrap"] == "clamp"
