"""EWA's work per pixel is bounded by its anisotropy cap (ewa.cpp: fewer than
155 ewa_max_anisotropy texels a pixel), whatever the footprint's size, and its
colours stay within the range of the texels it weighs."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require

import ffmip
from helpers import random_texture

hypothesis = require("hypothesis")
from hypothesis import given, settings, strategies as st  # noqa: E402

#: ewa.cpp's bound: texels a pixel < TEXELS_PER_ANISOTROPY * ewa_max_anisotropy.
TEXELS_PER_ANISOTROPY = 155
WRAPS = ("repeat", "clamp", "black", "mirror")


def square(centre, half):
    """The axis-aligned square of half-width ``half`` UV about ``centre``, (1, 4, 2)."""
    cu, cv = centre
    return np.array([[[cu - half, cv - half], [cu + half, cv - half], [cu + half, cv + half], [cu - half, cv + half]]])


def texel_range(tex, wrap):
    """(lo, hi) of the values a filter may reach: the texels, and 0 under black."""
    lo, hi = float(tex.min()), float(tex.max())
    return (min(lo, 0.0), max(hi, 0.0)) if wrap == "black" else (lo, hi)


@pytest.mark.parametrize("wrap", WRAPS)
def test_a_footprint_1000_uv_wide_weighs_a_bounded_number_of_texels(wrap):
    """Issue 19: on an 8 x 8 texture this weighed 3.1 million texels."""
    mip = ffmip.MipMap(random_texture(8, 8, 3, seed=1), wrap)
    r = ffmip.filter(mip, square((0.5, 0.5), 500.0), mode="ewa")
    assert 0 < r.texels[0] < TEXELS_PER_ANISOTROPY * 16, r.texels


def test_a_tiled_plane_to_the_horizon_is_bounded_in_every_pixel():
    """Issue 19: a ground plane tiled 100 times a unit, seen to the horizon
    at 160 x 120 pixels, ran for minutes; every pixel is within the bound now."""
    from ffmip import synthetic

    tex = random_texture(8, 8, 3, seed=6)
    quads, mask = synthetic.plane_view(160, 120, pitch_deg=5.0, tile=0.01, max_distance=1e5)
    q = quads[mask]
    r = ffmip.filter(ffmip.MipMap(tex), q, mode="ewa")
    assert len(q) > 10_000 and (r.texels > 0).all() and r.texels.max() < TEXELS_PER_ANISOTROPY * 16, r.texels.max()
    assert (r.colors >= tex.min((0, 1))).all() and (r.colors <= tex.max((0, 1))).all()


def test_repeat_texture_far_beyond_its_size_gives_its_mean():
    """Under repeat every texel of the top level is the texture's mean, so the
    shrunk ellipse there gives exactly that mean."""
    tex = random_texture(8, 8, 3, seed=2)
    mip = ffmip.MipMap(tex)
    r = ffmip.filter(mip, square((0.3, 0.7), 500.0), mode="ewa")
    assert np.allclose(r.colors[0], mip.level(mip.levels - 1)[0, 0], rtol=0, atol=1e-6)
    assert np.allclose(r.colors[0], tex.mean((0, 1)), rtol=0, atol=1e-5)


def test_texel_count_of_a_huge_footprint_does_not_overflow():
    """Issue 19: a huge black-wrap footprint's count overflowed int32 (negative)."""
    mip = ffmip.MipMap(random_texture(6, 23, 1, seed=3), "black")
    r = ffmip.filter(mip, square((0.5, 0.5), 1e4), mode="ewa", ewa_max_anisotropy=1.0)
    assert 0 < r.texels[0] < TEXELS_PER_ANISOTROPY


@pytest.mark.parametrize("half", [50.0, 1000.0])
def test_black_wrap_colour_stays_within_the_texels_range(half):
    """Issue 19: 23 x 6 texels in [0, 1], black wrap, ewa_max_anisotropy 1 gave
    colours below 0. The float sums over a million texels stagnated (a sum
    of 2^17 stops growing by weights under 2^-7), and the weights' sum and the
    weighted values' stagnated at different points: not a convex combination
    any more. Sums are in double now, over a bounded count."""
    tex = random_texture(6, 23, 1, seed=3)
    mip = ffmip.MipMap(tex, "black")
    r = ffmip.filter(mip, square((0.5, 0.5), half), mode="ewa", ewa_max_anisotropy=1.0)
    lo, hi = texel_range(tex, "black")
    assert lo <= r.colors.min() and r.colors.max() <= hi, r.colors


def test_a_thin_texture_bounds_the_ellipse_along_its_one_texel_axis():
    """4096 x 1: from level 12 down its v axis is one texel, so a round
    footprint spans hundreds of texels there unless the ellipse is shrunk."""
    mip = ffmip.MipMap(random_texture(1, 4096, 1, seed=4))
    q = np.array([[[0, 0], [1000 / 4096, 0], [1000 / 4096, 1000], [0, 1000]]], np.float64)
    r = ffmip.filter(mip, q, mode="ewa")
    assert 0 < r.texels[0] < TEXELS_PER_ANISOTROPY * 16


huge = st.floats(1.0, 1e6)
size = st.sampled_from([1, 2, 3, 5, 8, 23, 64])


@settings(max_examples=60)
@given(h=size, w=size, wrap=st.sampled_from(WRAPS), anisotropy=st.sampled_from([1.0, 2.5, 16.0, 64.0]),
       centre=st.tuples(st.floats(-1e5, 1e5), st.floats(-1e5, 1e5)), half=st.tuples(huge, huge),
       shear=st.floats(-2, 2), seed=st.integers(0, 2**16))
def test_random_huge_footprints_weigh_at_most_the_bound(h, w, wrap, anisotropy, centre, half, shear, seed):
    """Parallelograms up to 10^6 UV a side, anywhere, on any texture size and
    wrap: texels a pixel within the bound, colours within the texels' range."""
    tex = random_texture(h, w, 2, seed=seed)
    mip = ffmip.MipMap(tex, wrap)
    c = np.array(centre)
    a, b = np.array([half[0], 0.0]), np.array([shear * half[1], half[1]])
    q = np.array([[c - a - b, c + a - b, c + a + b, c - a + b]])
    r = ffmip.filter(mip, q, mode="ewa", ewa_max_anisotropy=anisotropy)
    assert 0 < r.texels[0] < TEXELS_PER_ANISOTROPY * anisotropy, r.texels
    lo, hi = texel_range(tex, wrap)
    assert lo <= r.colors.min() and r.colors.max() <= hi, (r.colors, lo, hi)

