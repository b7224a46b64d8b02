"""The OpenImageIO TextureSystem peer (ffmip.report.peers.oiio): its .tx
holds ffmip's pyramid, its lookups see ffmip's UV conventions (t flipped,
every wrap), its trilinear picks ffmip's level, and results() gives the
report what the peer protocol asks for.

Needs the harness, i.e. Debian's libopenimageio-dev and a C++ compiler
(CI installs them; under FFMIP_REQUIRE_BPY=1 their absence fails)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require, unavailable

import ffmip
from ffmip.report.context import ModeSpec, ReportContext, Scene
from ffmip.report.peers import PeerUnavailable, oiio


@pytest.fixture(scope="session")
def harness(tmp_path_factory):
    """The harness, compiled once per session into a fresh cache folder
    (never the user's)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FFMIP_CACHE_DIR", str(tmp_path_factory.mktemp("oiio-cache")))
        try:
            return oiio.harness()  # kept for the process: later calls reuse it
        except PeerUnavailable as e:
            unavailable(f"the OpenImageIO peer cannot build: {e.reason}")


def squares(centres: np.ndarray, side: float) -> np.ndarray:
    """float64 (n, 4, 2) axis-aligned squares of ``side`` (UV) around
    ``centres`` (n, 2), counter-clockwise from the lower-left corner."""
    h = side / 2
    offsets = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    return centres[:, None, :] + offsets[None]


def multiscale_checkerboard(n: int = 256) -> np.ndarray:
    """float32 (n, n, 1): checkerboards of squares 1, 2, 4, ... texels
    summed with falling weights, in [0, 1]. Its box pyramid's level l keeps
    only the boards of squares 2^l and larger, so every level looks
    different from the next and a wrong level shows in the colour."""
    j, i = np.mgrid[0:n, 0:n]
    tex = np.zeros((n, n))
    for k in range(int(np.log2(n))):
        tex += 0.8**k * np.where(((i >> k) + (j >> k)) & 1, 1.0, -1.0)
    tex = (tex - tex.min()) / (tex.max() - tex.min())
    return tex[:, :, None].astype(np.float32)


def peer_scene(mip: ffmip.MipMap, quads: np.ndarray) -> Scene:
    n = len(quads)
    return Scene(name="synthetic:oiio", title="OIIO test", size=(1, n), quads=quads,
                 pixels=np.arange(n, dtype=np.int64), mip=mip, builder=None, builder_args={}, image_name=None, frame=0)


@pytest.mark.parametrize("shape", [(256, 256, 4), (64, 128, 3), (32, 16, 1)])
def test_tx_holds_ffmips_pyramid_level_by_level(harness, tmp_path, shape):
    oiio_py = require("OpenImageIO")
    texels = np.random.default_rng(1).random(shape, dtype=np.float32)  # alpha too: nothing premultiplied
    mip = ffmip.MipMap(texels)
    tx = oiio.write_texture(mip, tmp_path / "t.tx")
    inp = oiio_py.ImageInput.open(str(tx))
    try:
        levels = 0
        while inp.seek_subimage(0, levels):
            got = inp.read_image(oiio_py.FLOAT).reshape(mip.level_shape(levels) + (shape[2],))
            # File scanline 0 is ffmip's top row.
            np.testing.assert_allclose(got, mip.level(levels)[::-1], rtol=0, atol=1e-6, err_msg=f"level {levels}")
            levels += 1
    finally:
        inp.close()
    assert levels == mip.levels


def test_odd_sizes_halve_down_and_the_notes_say_so(harness, tmp_path):
    oiio_py = require("OpenImageIO")
    mip = ffmip.MipMap(np.zeros((100, 60, 1), np.float32))
    inp = oiio_py.ImageInput.open(str(oiio.write_texture(mip, tmp_path / "odd.tx")))
    try:
        shapes = []
        while inp.seek_subimage(0, len(shapes)):
            shapes.append((inp.spec().height, inp.spec().width))
    finally:
        inp.close()
    assert shapes[:3] == [mip.level_shape(l) for l in range(3)] == [(100, 60), (50, 30), (25, 15)]
    assert shapes[3] == (12, 7) and mip.level_shape(3) == (13, 8)
    (got,) = oiio.results(ReportContext(tmp_path, quick=True, scenes=[], modes=[]),
                          peer_scene(mip, squares(np.full((1, 2), 0.5), 0.1)), modes=oiio.MODES[:1])
    assert "the texture is 60 x 100" in got.notes and "round odd sizes down" in got.notes


def test_trilinear_picks_ffmips_level_on_axis_aligned_squares(harness, tmp_path):
    mip = ffmip.MipMap(multiscale_checkerboard(256))
    centres = np.random.default_rng(2).random((300, 2))
    for texels in (1, 2, 4, 8, 16):
        quads = squares(centres, texels / 256)
        ffmip_tri = ffmip.filter(mip, quads, mode="trilinear")
        np.testing.assert_allclose(ffmip_tri.level, np.log2(texels))
        (got,) = oiio.results(ReportContext(tmp_path, quick=True, scenes=[], modes=[]), peer_scene(mip, quads),
                              modes=oiio.MODES[:1])
        assert got.spec == ModeSpec("OIIO trilinear", None, "oiio")
        np.testing.assert_allclose(got.colors, ffmip_tri.colors, rtol=0, atol=1e-5, err_msg=f"{texels} texels")
        # The next level's colours lie a thousand tolerances away: a level
        # off would fail above.
        next_level = ffmip.filter(mip, squares(centres, 2 * texels / 256), mode="trilinear").colors
        assert np.abs(next_level - got.colors).mean() > 0.01


@pytest.mark.parametrize("wrap_u, wrap_v", [("repeat", "clamp"), ("black", "mirror"), ("mirror", "repeat"),
                                            ("clamp", "black")])
def test_lookups_follow_ffmips_uv_and_wraps(harness, wrap_u, wrap_v):
    # Footprints far below a texel: both filter level 0 bilinearly at the
    # centre, so any flip of t or wrap mismatch shows; centres well outside
    # [0, 1] on both axes, on a texture with no symmetry.
    texels = np.random.default_rng(3).random((16, 8, 3), dtype=np.float32)
    mip = ffmip.MipMap(texels, wrap_u=wrap_u, wrap_v=wrap_v)
    quads = squares(np.random.default_rng(4).uniform(-1.5, 2.5, (400, 2)), 0.01 / 16)
    with oiio.Session(oiio.texture_for(mip), quads, 3, wrap_u, wrap_v) as s:
        got = s.colors("trilinear")
    np.testing.assert_allclose(got, ffmip.filter(mip, quads, mode="bilinear").colors, rtol=0, atol=1e-5)


def test_results_follow_the_peer_protocol(harness, tmp_path):
    mip = ffmip.MipMap(multiscale_checkerboard(64))
    rng = np.random.default_rng(5)
    # Anisotropic footprints, 1 x 8 texels, at any angle.
    angle = rng.uniform(0, np.pi, 200)
    along = np.stack([np.cos(angle), np.sin(angle)], 1) * 8 / 64
    across = np.stack([-np.sin(angle), np.cos(angle)], 1) / 64
    c = rng.random((200, 2))
    quads = np.stack([c - along / 2 - across / 2, c + along / 2 - across / 2, c + along / 2 + across / 2,
                      c - along / 2 + across / 2], 1)
    scene = peer_scene(mip, quads)
    ctx = ReportContext(tmp_path, quick=True, scenes=[scene], modes=[ModeSpec.of("trilinear")], peers=[oiio])
    got = ctx.peer_results(scene)  # the core's own checks of a peer's results
    assert [r.spec.label for r in got] == [m.label for m in oiio.MODES]
    info = oiio.library()
    assert info["version"].startswith(("2.", "3."))
    by_label = {r.spec.label: r for r in got}
    for r in got:
        assert r.colors.shape == (200, 1) and r.colors.dtype == np.float32
        assert r.ns_per_pixel_1 > 0 and r.ns_per_pixel_all is None and r.level is None
        assert f"built for SIMD {info['simd']} only" in r.notes and info["header_version"] in r.notes
    # Anisotropic filtering sees the long axis that trilinear blurs over:
    # closer to the exact box filter.
    ref = ffmip.filter(mip, quads, mode="reference").colors
    err = {k: float(np.sqrt(np.mean((r.colors - ref) ** 2))) for k, r in by_label.items()}
    assert err["OIIO aniso 16 bilinear"] < err["OIIO trilinear"], err


def test_the_cache_holds_the_whole_texture_while_timing(harness):
    mip = ffmip.MipMap(multiscale_checkerboard(512))
    rng = np.random.default_rng(6)
    quads = np.concatenate([squares(rng.random((2000, 2)), side) for side in (0.5 / 512, 4 / 512, 64 / 512)])
    with oiio.Session(oiio.texture_for(mip), quads, 1, "repeat", "repeat") as s:
        for m in oiio.MODES:
            s.time(m.harness)  # the untimed pass and one timed pass
        warm = s.stats()
        for m in oiio.MODES:
            s.time(m.harness, 2)
        after = s.stats()
    # Level 0 alone is 64 tiles of 64^2 (the sub-texel squares read all of
    # it); every tile was read once, and none again while timing.
    assert warm["tiles_created"] > 64 and warm["bytes_read"] > 512 * 512 * 4
    assert after == warm and after["redundant_tiles"] == 0


def test_bad_mode_is_an_error_that_names_it(harness):
    mip = ffmip.MipMap(np.ones((4, 4, 1), np.float32))
    with oiio.Session(oiio.texture_for(mip), squares(np.full((1, 2), 0.5), 0.25), 1, "repeat", "repeat") as s:
        with pytest.raises(RuntimeError, match="bicubical"):
            s.colors("aniso16-bicubical")
        assert s.colors("trilinear").shape == (1, 1)  # the session goes on


def test_a_harness_that_cannot_start_says_why(harness, tmp_path):
    with pytest.raises(RuntimeError, match=r"oiio_texture ended \(status 1\): .*cannot open texture"):
        oiio.Session(tmp_path / "missing.tx", squares(np.full((1, 2), 0.5), 0.25), 1, "repeat", "repeat")


def test_missing_library_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setenv("PKG_CONFIG_LIBDIR", str(tmp_path))  # pkg-config then knows no package
    monkeypatch.setenv("PKG_CONFIG_PATH", "")
    with pytest.raises(PeerUnavailable, match="apt-get install libopenimageio-dev"):
        oiio.harness()


def test_widest_simd_names_the_widest_extension():
    assert oiio.widest_simd("sse2,sse3,ssse3,sse41,sse42,avx,avx2,fma,f16c,popcnt") == "avx2"
    assert oiio.widest_simd("sse2,sse3,avx512f,avx512dq,avx,avx2") == "avx512f"
    assert oiio.widest_simd("neon") == "neon"
