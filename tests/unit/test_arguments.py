"""Wrong arguments raise TypeError / ValueError (both ffmip.Error too) whose
message names the argument."""

from __future__ import annotations

import numpy as np
import pytest

import ffmip
from ffmip import synthetic

GOOD_TEX = np.zeros((4, 4, 3), np.float32)
GOOD_Q = np.full((2, 4, 2), 0.5)


@pytest.fixture(scope="module")
def mip():
    return ffmip.MipMap(GOOD_TEX)


@pytest.mark.parametrize("texels,exc", [
    (np.zeros((4, 4, 3), np.uint8), TypeError),
    (np.zeros((4, 4, 3), np.int32), TypeError),
    (np.zeros((4, 4, 3), np.float16), TypeError),
    (np.zeros((4, 4, 3), np.complex64), TypeError),
    (np.zeros((4, 4, 3), bool), TypeError),
    (np.zeros(16, np.float32), ValueError),
    (np.zeros((2, 4, 4, 3), np.float32), ValueError),
    (np.zeros((4, 4, 0), np.float32), ValueError),
    (np.zeros((4, 4, 5), np.float32), ValueError),
    (np.zeros((0, 4, 3), np.float32), ValueError),
    (np.zeros((4, 0), np.float32), ValueError),
])
def test_bad_texels(texels, exc):
    with pytest.raises(exc, match="texels"):
        ffmip.MipMap(texels)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_texels_are_rejected(bad):
    tex = np.ones((5, 3, 2), np.float32)
    tex[4, 2, 1] = bad
    with pytest.raises(ValueError, match="texels"):
        ffmip.MipMap(tex)
    with pytest.raises(ValueError, match="texels"):
        ffmip.MipMap(tex.astype(np.float64))


def test_float64_texels_beyond_float32_range_are_rejected():
    tex = np.ones((2, 2, 1), np.float64)
    tex[0, 0, 0] = 1e300  # finite in float64, inf once stored as float32
    with pytest.raises(ValueError, match="texels"):
        ffmip.MipMap(tex)


def test_texels_beyond_the_limit_are_rejected_and_at_the_limit_give_finite_results():
    """Texels of +-3e38 are finite, but their differences overflow float32, and
    the filters returned NaN from them: they are refused. At +-TEXEL_LIMIT
    every mode gives finite colours within the limit."""
    tex = np.zeros((16, 16, 1), np.float32)
    tex[::2] = 3e38
    tex[1::2] = -3e38
    with pytest.raises(ValueError, match="texels must lie within"):
        ffmip.MipMap(tex)
    tex = np.where(tex > 0, ffmip.TEXEL_LIMIT, -ffmip.TEXEL_LIMIT).astype(np.float32)
    mip = ffmip.MipMap(tex)
    sets = synthetic.standard_sets(16, n=300)
    quads = np.concatenate([sets["aniso_4"], sets["isotropic"], sets["grazing_plane"][::20]])
    for mode in ffmip.MODES:
        for kw in ([dict(M=8), dict(M=64, snapping="integer", weights="float")] if mode.startswith("ffm") else [{}]):
            c = ffmip.filter(mip, quads, mode=mode, **kw).colors
            assert np.isfinite(c).all() and np.abs(c).max() <= np.float32(ffmip.TEXEL_LIMIT) * (1 + 1e-6), (mode, kw)


@pytest.mark.parametrize("kw,exc,name", [
    (dict(wrap="tile"), ValueError, "wrap"),
    (dict(wrap="Repeat"), ValueError, "wrap"),
    (dict(wrap=1), TypeError, "wrap"),
    (dict(wrap=None), TypeError, "wrap"),
    (dict(wrap_u="tile"), ValueError, "wrap_u"),
    (dict(wrap_v=2), TypeError, "wrap_v"),
])
def test_bad_wrap(kw, exc, name):
    with pytest.raises(exc, match=name):
        ffmip.MipMap(GOOD_TEX, **kw)


def test_per_axis_wrap_is_kept():
    m = ffmip.MipMap(GOOD_TEX, "clamp", wrap_v="black")
    assert (m.wrap_u, m.wrap_v) == ("clamp", "black")


@pytest.mark.parametrize("name,value", [("shape", (8, 8, 3)), ("wrap_u", "clamp"), ("wrap_v", "black")])
def test_shape_and_wraps_are_read_only(name, value):
    """They describe the texture built in the native core; setting them would
    change nothing there, so it is refused."""
    m = ffmip.MipMap(np.zeros((4, 5), np.float32))
    before = getattr(m, name)
    assert before == {"shape": (4, 5, 1), "wrap_u": "repeat", "wrap_v": "repeat"}[name]
    with pytest.raises(AttributeError):
        setattr(m, name, value)
    assert getattr(m, name) == before


@pytest.mark.parametrize("quads,exc", [
    (np.zeros((2, 4, 2), np.int64), TypeError),
    (np.zeros((2, 4, 2), np.float16), TypeError),
    (np.zeros((2, 4, 2), object), TypeError),
    (np.zeros((2, 3, 2)), ValueError),
    (np.zeros((2, 4, 3)), ValueError),
    (np.zeros((8,)), ValueError),
    (np.zeros((2, 8)), ValueError),
    (np.float64(0.5), ValueError),
])
def test_bad_quads(mip, quads, exc):
    with pytest.raises(exc, match="quads"):
        ffmip.filter(mip, quads)


@pytest.mark.parametrize("kw,exc,name", [
    (dict(mode="bicubic"), ValueError, "mode"),
    (dict(mode="FFM"), ValueError, "mode"),
    (dict(mode=3), TypeError, "mode"),
    (dict(mode=None), TypeError, "mode"),
    (dict(M=12), ValueError, "M"),
    (dict(M=128), ValueError, "M"),
    (dict(M=4), ValueError, "M"),
    (dict(M=0), ValueError, "M"),
    (dict(M=16.0), TypeError, "M"),
    (dict(M="16"), TypeError, "M"),
    (dict(M=True), TypeError, "M"),
    (dict(snapping="round"), ValueError, "snapping"),
    (dict(snapping=0), TypeError, "snapping"),
    (dict(threads=-1), ValueError, "threads"),
    (dict(threads=1.5), TypeError, "threads"),
    (dict(threads="2"), TypeError, "threads"),
    (dict(threads=True), TypeError, "threads"),
    (dict(weights="half"), ValueError, "weights"),
    (dict(weights=8), TypeError, "weights"),
    (dict(exact_window="grow"), ValueError, "exact_window"),
    (dict(collapsed="drop"), ValueError, "collapsed"),
    (dict(collapsed=1), TypeError, "collapsed"),
    (dict(midline_width=-1.0), ValueError, "midline_width"),
    (dict(midline_width=float("inf")), ValueError, "midline_width"),
    (dict(midline_width="1"), TypeError, "midline_width"),
    (dict(isotropy_limit=0.5), ValueError, "isotropy_limit"),
    (dict(isotropy_limit=float("nan")), ValueError, "isotropy_limit"),
    (dict(isotropy_limit="2"), TypeError, "isotropy_limit"),
    (dict(ewa_max_anisotropy=0.0), ValueError, "ewa_max_anisotropy"),
    (dict(ewa_max_anisotropy=float("inf")), ValueError, "ewa_max_anisotropy"),
    (dict(fa_max_probes=0), ValueError, "fa_max_probes"),
    (dict(fa_max_probes=2.0), TypeError, "fa_max_probes"),
    (dict(supersample=0), ValueError, "supersample"),
    (dict(supersample=1000), ValueError, "supersample"),
    (dict(supersample=None), TypeError, "supersample"),
    (dict(two_windows="yes"), TypeError, "two_windows"),
])
def test_bad_filter_options(mip, kw, exc, name):
    with pytest.raises(exc, match=rf"\b{name}\b") as info:
        ffmip.filter(mip, GOOD_Q, **kw)
    assert isinstance(info.value, ffmip.Error)


def test_bad_options_are_rejected_for_every_mode(mip):
    # the check does not depend on the mode actually using the option
    for mode in ffmip.MODES:
        with pytest.raises(ValueError, match="M"):
            ffmip.filter(mip, GOOD_Q, mode=mode, M=12)


def test_mip_must_be_a_mipmap():
    with pytest.raises(TypeError, match="mip"):
        ffmip.filter(GOOD_TEX, GOOD_Q)
    with pytest.raises(TypeError, match="mip"):
        ffmip.paper_premise(GOOD_TEX, GOOD_Q)


def test_numpy_integer_options_are_accepted(mip):
    r = ffmip.filter(mip, GOOD_Q, M=np.int64(32), threads=np.int32(2), supersample=np.int16(3), mode="ffm")
    assert r.colors.shape == (2, 3)


def test_level_index_out_of_range(mip):
    with pytest.raises(IndexError):
        mip.level(mip.levels)
    with pytest.raises(IndexError):
        mip.level(-1)


def test_paper_premise_arguments(mip):
    with pytest.raises(ValueError, match="M"):
        ffmip.paper_premise(mip, GOOD_Q, M=12)
    with pytest.raises(ValueError, match="snapping"):
        ffmip.paper_premise(mip, GOOD_Q, snapping="x")
    with pytest.raises(ValueError, match="quads"):
        ffmip.paper_premise(mip, np.zeros((2, 3, 2)))
