"""Contact sheets (ffmip.sheet), bpy-free: bakes written by the bake writer
from an analytic plane view, assembled, and the sheet read back."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ffmip
from ffmip import bake, io, sheet, synthetic

from conftest import require

oiio = require("OpenImageIO")

MODES = ["trilinear", "ffm", "reference"]


def _bake(out, frames=(1, 2), size=(40, 30)):
    """A bake of MODES over an analytic plane view; the view moves a little per frame."""
    mip = ffmip.MipMap(synthetic.checkerboard(64, 8)[..., :3])
    stats = {m: [] for m in MODES}
    images = {}
    for frame in frames:
        quads, mask = synthetic.plane_view(*size, pitch_deg=25.0 + frame, camera_height=0.3)
        for mode in MODES:
            rgba, res, secs = bake.filter_view(mip, quads, mask, mode)
            bake.write_frame(out, mode, frame, rgba)
            stats[mode].append(bake.view_stats(res, mask, secs, mode=mode, frame=frame))
            bake.write_stats(out, mode, {"options": {"M": 16}}, stats[mode])
            images[mode, frame] = rgba
    return images


def _read_png(path) -> np.ndarray:
    inp = oiio.ImageInput.open(str(path))
    try:
        return np.asarray(inp.read_image(0, 0, 0, 3, "uint8"))[::-1]  # row 0 at the bottom
    finally:
        inp.close()


def test_sheet_shows_each_bake_with_its_numbers(tmp_path):
    images = _bake(tmp_path / "bake")
    summary = sheet.contact_sheet(tmp_path / "bake", tmp_path / "sheet", crops=2, crop_size=8)
    assert [f["frame"] for f in summary["frames"]] == [1, 2]
    assert json.loads((tmp_path / "sheet" / "sheet.json").read_text()) == summary

    for fr in summary["frames"]:
        frame = fr["frame"]
        panels = {p["mode"]: p for p in fr["panels"]}
        assert list(panels) == ["ffm", "trilinear", "reference"]  # sorted modes, the reference last
        ref = images["reference", frame]
        mask = ref[..., 3] > 0
        for mode in ("ffm", "trilinear"):
            d = np.abs(images[mode, frame][mask, :3].astype(np.float64) - ref[mask, :3])
            assert panels[mode]["rmse"] == pytest.approx(np.sqrt((d * d).mean()), rel=1e-12)
            assert panels[mode]["ms"] is not None and panels[mode]["ms"] > 0
        assert panels["ffm"]["M"] == 16 and panels["trilinear"]["M"] is None
        assert panels["reference"]["rmse"] is None
        assert len(fr["crops"]) == 2

        png = _read_png(tmp_path / "sheet" / f"frame_{frame:04d}.png")
        h, w = mask.shape
        # Each column's image sits right under its label band: the bake in
        # sRGB through OCIO, as io.write_png encodes it, uncovered pixels grey.
        top = png.shape[0] - sheet.LABEL_HEIGHT - sheet.GAP  # label, a gap, then the image
        for col, mode in enumerate(["ffm", "trilinear", "reference"]):
            x0 = col * (w + sheet.GAP)
            got = png[top - h : top, x0 : x0 + w]
            rgb = np.where(mask[..., None], images[mode, frame][..., :3], np.float32(sheet.UNCOVERED))
            want = np.round(np.clip(io.builtin_config().from_scene_linear(rgb, "sRGB"), 0, 1) * 255)
            np.testing.assert_array_equal(got, want.astype(np.uint8))
            label = png[top + sheet.GAP : top + sheet.GAP + sheet.LABEL_HEIGHT, x0 : x0 + w]
            assert (label > 128).sum() > 50  # text was drawn

    if oiio.ImageOutput.create("gif") is None:  # OpenImageIO 3.0's wheels have no GIF writer
        assert summary["animation"].startswith("not written") and not (tmp_path / "sheet" / "sheet.gif").exists()
        return
    assert summary["animation"] == "sheet.gif"
    gif = oiio.ImageInput.open(str(tmp_path / "sheet" / "sheet.gif"))
    try:
        assert gif.spec().width == png.shape[1] and gif.spec().height == png.shape[0]
        assert gif.seek_subimage(1, 0) and not gif.seek_subimage(2, 0)  # two frames, no more
    finally:
        gif.close()


def test_crops_find_where_the_modes_differ():
    ref = np.zeros((50, 60, 4), np.float32)
    ref[..., 3] = 1
    other = ref.copy()
    other[30:38, 10:18, :3] = 1.0   # a strong difference
    other[5:9, 40:44, :3] = 0.5     # a weaker one
    crops = sheet.difference_crops([other], ref, ref[..., 3] > 0, count=3, size=8)
    assert crops[0] == sheet.Crop(10, 30, 8)
    assert crops[1].size == 8 and crops[1].x <= 40 and crops[1].x + 8 >= 44 and crops[1].y <= 5 and crops[1].y + 8 >= 9
    assert len(crops) == 2  # nothing differs elsewhere


def test_bad_requests_are_refused(tmp_path):
    _bake(tmp_path / "bake", frames=(1,))
    with pytest.raises(bake.BakeError, match="no bake of mode 'ewa'"):
        sheet.contact_sheet(tmp_path / "bake", tmp_path / "s", modes=["ewa"])
    with pytest.raises(bake.BakeError, match="frame 5"):
        sheet.contact_sheet(tmp_path / "bake", tmp_path / "s", frames=[5])
    with pytest.raises(bake.BakeError, match="crops"):
        sheet.contact_sheet(tmp_path / "bake", tmp_path / "s", crops=-1)
    with pytest.raises(bake.BakeError, match="no modes"):
        sheet.contact_sheet(tmp_path / "bake", tmp_path / "s", modes=["reference"])
    assert not (tmp_path / "s").exists()  # nothing written for a refused request
