"""The bpy-free half of the bake: filtering a view, its statistics and files
(the file formats themselves are tested in tests/io)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ffmip
from ffmip import bake, io, synthetic


def test_stats_of_ffm_adaptive_path_distribution():
    quads, mask = synthetic.plane_view(64, 64)
    mip = ffmip.MipMap(synthetic.checkerboard(256))
    rgba, res, secs = bake.filter_view(mip, quads, mask, "ffm_adaptive")
    st = bake.view_stats(res, mask, secs, mode="ffm_adaptive", frame=3)
    d = st["path_distribution"]
    assert d["pixels_filtered"] == mask.sum() == st["pixels_filtered"]
    assert d["trilinear"] + d["bilinear"] + d["ffm"] + d["ffm_two_windows"] + d["other"] == mask.sum()
    assert d["trilinear"] > 0 and d["ffm"] + d["ffm_two_windows"] > 0
    hist = st["level_histogram"]
    assert sum(hist) == mask.sum() and len(hist) == int(np.floor(res.level.max())) + 1
    assert st["texels_per_pixel"] == pytest.approx(res.texels.mean(), abs=1e-6)
    assert np.array_equal(rgba[..., 3], mask.astype(np.float32))
    assert not rgba[~mask].any()
    json.dumps(st)


def test_filter_selected_is_filter_view_on_quads_gathered_once():
    quads, mask = synthetic.plane_view(40, 24)
    mip = ffmip.MipMap(synthetic.checkerboard(64))
    rgba, res, _ = bake.filter_view(mip, quads, mask, "ffm")
    again, res2, _ = bake.filter_selected(mip, quads[mask], mask, "ffm")
    assert np.array_equal(rgba, again) and np.array_equal(res.colors, res2.colors)
    with pytest.raises(ValueError, match=f"selected holds {mask.sum() - 1} quads; the mask selects {mask.sum()}"):
        bake.filter_selected(mip, quads[mask][1:], mask, "ffm")


def test_check_modes():
    assert bake.check_modes("ffm, trilinear,ffm") == ["ffm", "trilinear"]
    assert bake.check_modes("all") == list(ffmip.MODES)
    with pytest.raises(bake.BakeError, match="unknown mode.*bogus"):
        bake.check_modes("ffm,bogus")
    with pytest.raises(bake.BakeError, match="no modes"):
        bake.check_modes("")


def test_write_frame_and_stats(tmp_path):
    """The bake's files land under out/<mode>/, through ffmip.io's writers,
    and the same view gives the same bytes."""
    quads, mask = synthetic.plane_view(24, 16)
    rgba, res, _ = bake.filter_view(ffmip.MipMap(synthetic.checkerboard(64)), quads, mask, "trilinear")
    files = bake.write_frame(tmp_path / "a", "trilinear", 7, rgba)
    assert [p.relative_to(tmp_path / "a").as_posix() for p in files] == ["trilinear/frame_0007.exr",
                                                                         "trilinear/frame_0007.png"]
    assert np.array_equal(io.read_texture(files[0]), rgba)
    st = bake.view_stats(res, mask, None, mode="trilinear", frame=7)
    path = bake.write_stats(tmp_path / "a", "trilinear", {"texture": "board"}, [st])
    assert json.loads(path.read_text())["frames"][0]["frame"] == 7
    again = bake.write_frame(tmp_path / "b", "trilinear", 7, rgba.copy())
    assert [p.read_bytes() for p in files] == [p.read_bytes() for p in again]
    assert not list(tmp_path.rglob(".*"))  # no temporary left behind
