"""Image files through OpenImageIO (ffmip.io.files): round trips, row
order, alpha, deterministic bytes, atomic writes, texture reading."""

from __future__ import annotations

import os
import signal
import types
import zlib

import numpy as np
import OpenImageIO as oiio
import pytest

from ffmip import io
from test_colour import assert_decodes_srgb, iec_srgb_encode


def _image(h=37, w=23, seed=0):
    rng = np.random.default_rng(seed)
    img = rng.uniform(-0.5, 4.0, (h, w, 4)).astype(np.float32)
    img[..., 3] = rng.integers(0, 2, (h, w))
    img[0, 0, :3] = (1.0, 2.0, 3.0)  # bottom-left pixel
    return img


def _read(path, fmt="float", unassociated=False):
    config = oiio.ImageSpec()
    if unassociated:
        config.attribute("oiio:UnassociatedAlpha", 1)  # the file's colour as stored, not premultiplied
    inp = oiio.ImageInput.open(str(path), config)
    assert inp is not None, oiio.geterror()
    spec = inp.spec()
    pixels = inp.read_image(fmt)
    inp.close()
    return spec, pixels


def test_exr_round_trips_bit_exactly_row_0_at_the_bottom(tmp_path):
    img = _image()
    path = io.write_exr(tmp_path / "a.exr", img)
    spec, back = _read(path)
    assert spec.channelnames == ("R", "G", "B", "A") and spec.format == oiio.FLOAT
    assert spec.get_string_attribute("compression") == "zip"
    assert np.array_equal(back[::-1], img)
    assert tuple(back[-1, 0, :3]) == (1.0, 2.0, 3.0)  # the file's last row is the array's row 0


def test_exr_constant_image_compresses(tmp_path):
    path = io.write_exr(tmp_path / "z.exr", np.zeros((64, 64, 4), np.float32))
    assert path.stat().st_size < 64 * 64 * 16 / 20


def test_exr_header_has_no_time_stamp_and_bytes_repeat(tmp_path):
    img = _image(50, 40, 3)
    a, b = io.write_exr(tmp_path / "a.exr", img), io.write_exr(tmp_path / "b.exr", img.copy())
    assert a.read_bytes() == b.read_bytes()
    spec, _ = _read(a)
    assert spec.get_string_attribute("DateTime", "") == ""  # OpenImageIO stamps the time unless told not to
    names = {p.name for p in spec.extra_attribs}
    assert not names & {"HostComputer", "Software", "Artist"}


def _png_chunks(data: bytes) -> list[bytes]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, kinds = 8, []
    while pos < len(data):
        n = int.from_bytes(data[pos : pos + 4], "big")
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        assert int.from_bytes(data[pos + 8 + n : pos + 12 + n], "big") == zlib.crc32(kind + body)
        kinds.append(kind)
        pos += 12 + n
    return kinds


def test_png_is_srgb_encoded_with_straight_alpha(tmp_path):
    img = _image()
    img[..., 3] = np.random.default_rng(5).uniform(0, 1, img.shape[:2])  # partial alpha: not premultiplied
    path = io.write_png(tmp_path / "a.png", img)
    spec, back = _read(path, "uint8", unassociated=True)
    back = back[::-1].astype(np.float64)
    assert spec.format == oiio.UINT8 and spec.nchannels == 4
    # Independent of OCIO: the bytes are the IEC formula's encoding, rounded (OCIO's fast pow may tip a tie).
    want = iec_srgb_encode(np.clip(img[..., :3], 0, 1)) * 255
    assert np.abs(back[..., :3] - want).max() <= 0.5 + 0.01
    assert np.array_equal(back[..., 3], np.round(img[..., 3] * 255))
    assert tuple(back[0, 0, :3]) == (255, 255, 255)  # bottom-left (1, 2, 3) clipped to white


def test_png_bytes_repeat_and_carry_no_time(tmp_path):
    img = np.clip(_image(20, 30, 1), 0, 1)
    a, b = io.write_png(tmp_path / "a.png", img), io.write_png(tmp_path / "b.png", img.copy())
    assert a.read_bytes() == b.read_bytes()
    kinds = _png_chunks(a.read_bytes())
    assert kinds[0] == b"IHDR" and kinds[-1] == b"IEND" and b"tIME" not in kinds


def test_writers_refuse_bad_shapes(tmp_path):
    for bad in (np.zeros((4, 4, 3), np.float32), np.zeros((0, 4, 4), np.float32), np.zeros((4, 4), np.float32)):
        with pytest.raises(ValueError, match=r"\(H, W, 4\) RGBA"):
            io.write_exr(tmp_path / "x.exr", bad)
    assert not list(tmp_path.iterdir())


def test_atomic_write_leaves_no_partial_file(tmp_path):
    target = tmp_path / "sub" / "x.bin"
    io.atomic_write(target, b"old")
    with pytest.raises(TypeError):
        io.atomic_write(target, object())  # fails inside the write
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.bin"]
    with pytest.raises(io.ImageFileError, match="cannot write .xyz files"):  # fails inside OpenImageIO's part
        io.write_exr(target.with_suffix(".xyz"), np.ones((2, 2, 4), np.float32))
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.bin"]


class _CtrlCBeforeWriteImage:
    """An OpenImageIO ImageOutput that gets Ctrl-C after ``open``, just
    before ``write_image``: where a bake's interrupted PNG write once left
    libpng's "No IDATs written into file" on stderr."""

    def __init__(self, out):
        self._out = out

    def write_image(self, *args):
        signal.raise_signal(signal.SIGINT)
        return self._out.write_image(*args)

    def __getattr__(self, name):
        return getattr(self._out, name)


@pytest.mark.parametrize("write, suffix", [(io.write_png, ".png"), (io.write_exr, ".exr")])
def test_ctrl_c_during_a_write_takes_effect_after_it(tmp_path, monkeypatch, capfd, write, suffix):
    image = _image()
    expected = write(tmp_path / f"expected{suffix}", image).read_bytes()
    interrupting = types.SimpleNamespace(**{name: getattr(oiio, name) for name in dir(oiio) if not name.startswith("__")})
    interrupting.ImageOutput = types.SimpleNamespace(create=lambda fmt: _CtrlCBeforeWriteImage(oiio.ImageOutput.create(fmt)))
    monkeypatch.setattr(io.files, "oiio", interrupting)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            write(tmp_path / f"x{suffix}", image)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)
    assert (tmp_path / f"x{suffix}").read_bytes() == expected  # whole, and no temporary beside it
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"expected{suffix}", f"x{suffix}"]
    assert capfd.readouterr().err == ""


def test_file_mode_follows_the_umask_at_write_time(tmp_path):
    old = os.umask(0o027)
    try:
        a = io.atomic_write(tmp_path / "a.json", b"{}")
        e = io.write_exr(tmp_path / "a.exr", np.ones((2, 2, 4), np.float32))
    finally:
        os.umask(old)
    assert a.stat().st_mode & 0o777 == 0o640 and e.stat().st_mode & 0o777 == 0o640
    b = io.atomic_write(tmp_path / "b.json", b"{}")
    assert b.stat().st_mode & 0o777 == 0o666 & ~old


def _write_png_bytes(path, rgb_u8):
    out = oiio.ImageOutput.create(str(path))
    h, w, c = rgb_u8.shape
    spec = oiio.ImageSpec(w, h, c, "uint8")
    spec.attribute("oiio:UnassociatedAlpha", 1)  # store the given colour, as PNG does (straight alpha)
    out.open(str(path), spec)
    out.write_image(rgb_u8)
    out.close()


def test_read_texture_colour_spaces(tmp_path):
    h, w = 6, 4
    rgb = (np.arange(h * w * 3).reshape(h, w, 3) * 7 % 256).astype(np.uint8)
    png = tmp_path / "t.png"
    _write_png_bytes(png, rgb)
    tex = io.read_texture(png)
    assert tex.shape == (h, w, 4) and tex.dtype == np.float32
    assert_decodes_srgb(tex[::-1, :, :3], rgb / 255.0)  # sRGB decoded, rows flipped
    assert np.all(tex[..., 3] == 1)
    assert np.array_equal(io.read_texture(png, colorspace="srgb"), tex)
    lin = io.read_texture(png, colorspace="linear")
    assert np.allclose(lin[::-1, :, :3], rgb / 255.0, atol=1e-7)
    acescg = io.read_texture(png, colorspace="ACEScg")
    want = io.ColourConfig().to_scene_linear((rgb / 255.0).astype(np.float32), "ACEScg")
    assert np.allclose(acescg[::-1, :, :3], want, atol=1e-6) and not np.allclose(acescg, lin, atol=1e-3)
    exr = tmp_path / "t.exr"
    vals = np.random.default_rng(1).uniform(0, 3, (h, w, 4)).astype(np.float32)
    io.write_exr(exr, vals)
    assert np.array_equal(io.read_texture(exr), vals)  # float: scene-linear, as is


def test_read_texture_grey_and_grey_alpha(tmp_path):
    grey = tmp_path / "g.png"
    v = np.array([[[0], [255]], [[51], [102]]], np.uint8)
    _write_png_bytes(grey, v)
    tex = io.read_texture(grey, colorspace="linear")
    assert np.allclose(tex[::-1, :, 0], v[..., 0] / 255.0) and np.array_equal(tex[..., 0], tex[..., 2])
    assert np.all(tex[..., 3] == 1)
    ga = tmp_path / "ga.png"
    _write_png_bytes(ga, np.concatenate([v, 255 - v], -1))
    tex = io.read_texture(ga, colorspace="linear")
    assert np.allclose(tex[::-1, :, 3], (255 - v[..., 0]) / 255.0)
    assert np.allclose(tex[::-1, :, 0], v[..., 0] / 255.0)  # straight colour, not premultiplied by the reader


def test_read_texture_errors(tmp_path):
    with pytest.raises(io.ImageFileError, match="cannot read texture"):
        io.read_texture(tmp_path / "missing.png")
    (tmp_path / "junk.png").write_bytes(b"not a png")
    with pytest.raises(io.ImageFileError, match="cannot read texture"):
        io.read_texture(tmp_path / "junk.png")
    png = tmp_path / "t.png"
    _write_png_bytes(png, np.zeros((2, 2, 3), np.uint8))
    with pytest.raises(io.ColourError, match="'Bogus' is not in the OCIO configuration"):
        io.read_texture(png, colorspace="Bogus")
