"""The bpy-free bake writer: EXR/PNG bytes, atomic writes, statistics."""

from __future__ import annotations

import json
import zlib

import numpy as np
import pytest
from conftest import require

import ffmip
from ffmip import bake, synthetic


def _image(h=37, w=23, seed=0):
    rng = np.random.default_rng(seed)
    img = rng.uniform(-0.5, 4.0, (h, w, 4)).astype(np.float32)
    img[..., 3] = rng.integers(0, 2, (h, w))
    return img


def test_exr_round_trips_through_openimageio(tmp_path):
    oiio = require("OpenImageIO")
    img = _image()
    img[0, 0, :3] = (1.0, 2.0, 3.0)  # bottom-left pixel
    path = tmp_path / "a.exr"
    bake.atomic_write(path, bake.exr_bytes(img))
    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    back = inp.read_image("float")
    inp.close()
    assert spec.channelnames == ("R", "G", "B", "A")
    assert spec.get_string_attribute("compression") == "zip"
    assert np.array_equal(back[::-1], img)  # bit-exact, row 0 at the bottom
    assert tuple(back[-1, 0, :3]) == (1.0, 2.0, 3.0)


def test_exr_constant_image_compresses():
    img = np.zeros((64, 64, 4), np.float32)
    assert len(bake.exr_bytes(img)) < 64 * 64 * 16 / 20


def test_png_round_trips_through_openimageio(tmp_path):
    oiio = require("OpenImageIO")
    img = np.clip(_image(), 0, 1)
    path = tmp_path / "a.png"
    bake.atomic_write(path, bake.png_bytes(img))
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # the file's colour as stored, not premultiplied
    inp = oiio.ImageInput.open(str(path), config)
    back = inp.read_image("uint8")[::-1]
    inp.close()
    want = np.round(bake.linear_to_srgb(img[..., :3]) * 255)
    assert np.array_equal(back[..., :3], want)
    assert np.array_equal(back[..., 3], np.round(img[..., 3] * 255))


def test_png_chunks_are_valid():
    data = bake.png_bytes(np.ones((3, 5, 4), np.float32))
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, kinds = 8, []
    while pos < len(data):
        n = int.from_bytes(data[pos : pos + 4], "big")
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        assert int.from_bytes(data[pos + 8 + n : pos + 12 + n], "big") == zlib.crc32(kind + body)
        kinds.append(kind)
        pos += 12 + n
    assert kinds == [b"IHDR", b"IDAT", b"IEND"]


def test_srgb_round_trip():
    x = np.linspace(0, 1, 1001, dtype=np.float32)
    assert np.abs(bake.linear_to_srgb(bake.srgb_to_linear(x)) - x).max() < 1e-5
    assert bake.srgb_to_linear(np.float32(1.0)) == pytest.approx(1.0)
    assert float(bake.srgb_to_linear(np.float32(0.5))) == pytest.approx(0.2140411, abs=1e-6)


def test_atomic_write_leaves_no_partial_file(tmp_path):
    target = tmp_path / "sub" / "x.bin"
    bake.atomic_write(target, b"old")

    with pytest.raises(TypeError):
        bake.atomic_write(target, object())  # fails inside the write
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.bin"]


def test_read_texture_colorspaces(tmp_path):
    oiio = require("OpenImageIO")
    h, w = 6, 4
    rgb = (np.arange(h * w * 3).reshape(h, w, 3) * 7 % 256).astype(np.uint8)
    png = tmp_path / "t.png"
    out = oiio.ImageOutput.create(str(png))
    out.open(str(png), oiio.ImageSpec(w, h, 3, "uint8"))
    out.write_image(rgb)
    out.close()
    tex = bake.read_texture(png)
    assert tex.shape == (h, w, 4) and tex.dtype == np.float32
    assert np.allclose(tex[::-1, :, :3], bake.srgb_to_linear(rgb / 255.0), atol=1e-6)  # sRGB decoded, flipped
    assert np.all(tex[..., 3] == 1)
    lin = bake.read_texture(png, colorspace="linear")
    assert np.allclose(lin[::-1, :, :3], rgb / 255.0, atol=1e-6)
    exr = tmp_path / "t.exr"
    vals = np.random.default_rng(1).uniform(0, 3, (h, w, 4)).astype(np.float32)
    bake.atomic_write(exr, bake.exr_bytes(vals))
    assert np.array_equal(bake.read_texture(exr), vals)  # float: linear, as is
    with pytest.raises(bake.BakeError, match="cannot read"):
        bake.read_texture(tmp_path / "missing.png")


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


def test_check_modes():
    assert bake.check_modes("ffm, trilinear,ffm") == ["ffm", "trilinear"]
    assert bake.check_modes("all") == list(ffmip.MODES)
    with pytest.raises(bake.BakeError, match="unknown mode.*bogus"):
        bake.check_modes("ffm,bogus")
    with pytest.raises(bake.BakeError, match="no modes"):
        bake.check_modes("")


def test_same_input_same_bytes():
    img = _image(50, 40, 3)
    assert bake.exr_bytes(img) == bake.exr_bytes(img.copy())
    assert bake.png_bytes(img) == bake.png_bytes(img.copy())
