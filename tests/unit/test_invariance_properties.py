"""Invariances (hypothesis): corner order and orientation, on random quads and
on quads with lattice corners, and whole-period shifts under repeat (bit for
bit on dyadic corners, to float32 precision at u = 1e4)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require

hypothesis = require("hypothesis")
from hypothesis import example, given, settings, strategies as st  # noqa: E402

import ffmip  # noqa: E402

import reference_impl as R  # noqa: E402
from helpers import ALL_MODES, mixed_quads, mode_options, random_texture, same_bits  # noqa: E402

# Modes whose result the design makes independent of corner labels bit for bit:
# FFM's level comes from the bounding box, the snap from each corner alone and
# the split "depends on the corners, not on their labels" (ffm_window.cpp), and
# ffm_exact integrates the canonically labelled quad (vec2.h's canonical).
# Elsewhere float sums run in another order, so a tolerance applies.
LABEL_EXACT = {"ffm", "ffm_exact"}
TOL = 2e-5

TEXTURES = {}


def _mip(key, wrap="repeat"):
    if (key, wrap) not in TEXTURES:
        h, w, c = key
        TEXTURES[key, wrap] = ffmip.MipMap(random_texture(h, w, c, seed=h + w), wrap)
    return TEXTURES[key, wrap]


tex_keys = st.sampled_from([(16, 16, 3), (37, 29, 1), (3, 5, 2), (64, 48, 4), (1, 1, 2)])
wraps = st.sampled_from(["repeat", "clamp", "black"])
seeds = st.integers(0, 2**31 - 1)
lattice_quads = st.lists(st.tuples(st.integers(-40, 80), st.integers(-40, 80)), min_size=4, max_size=4)


def _near_grid(q, mip):
    """Centres within rounding of a level-0 texel boundary (nearest may flip there)."""
    h, w = mip.level_shape(0)
    out = np.zeros(len(q), bool)
    for k in range(len(q)):
        c = R.footprint_center(R.period_shift(q[k], mip.wrap_u, mip.wrap_v)) * [w, h]
        out[k] = (np.abs(c - np.round(c)) < 1e-9).any()
    return out


# EWA weighs texels through a 128-entry Gaussian table (as pbrt): a centre that
# moves by one rounding step can move a texel to the next entry, about 1.6% of
# its weight. Lattice corners put texels exactly on entry boundaries often.
EWA_LUT_TOL = 0.02


def _compare(mode, a, b, mask=None, tol=TOL, touch=False):
    if touch and mode in LABEL_EXACT:
        # the trilinear fallback samples at the centre (see CENTRE_MODES)
        fb = int(ffmip.FilterPath.LEVEL_FALLBACK)
        keep = (a.path != fb) & (b.path != fb)
        a = type(a)(a.colors[keep], a.level[keep], a.texels[keep], a.path[keep])
        b = type(b)(b.colors[keep], b.level[keep], b.texels[keep], b.path[keep])
    if mode in LABEL_EXACT:
        assert same_bits(a.colors, b.colors) and same_bits(a.level, b.level)
        assert same_bits(a.texels, b.texels) and same_bits(a.path, b.path)
        return
    ca, cb = a.colors, b.colors
    if mask is not None:
        ca, cb = ca[~mask], cb[~mask]
    if mode == "nearest":
        assert np.array_equal(ca, cb)
    else:
        bad = np.abs(ca - cb).max(axis=1) > tol
        assert not bad.any(), (mode, np.nonzero(bad)[0][:5], ca[bad][:3], cb[bad][:3])


def _check_relabel(mip, q, mode, tol=TOL, touch=False):
    mask = _near_grid(q, mip) if mode == "nearest" else None
    for kw in mode_options(mode):
        base = ffmip.filter(mip, q, mode=mode, **kw)
        for s in (1, 2, 3):
            _compare(mode, base, ffmip.filter(mip, np.roll(q, s, axis=1), mode=mode, **kw), mask, tol, touch)
        _compare(mode, base, ffmip.filter(mip, q[:, [0, 3, 2, 1]], mode=mode, **kw), mask, tol, touch)
        _compare(mode, base, ffmip.filter(mip, q[:, ::-1], mode=mode, **kw), mask, tol, touch)


@pytest.mark.parametrize("mode", ALL_MODES)
@settings(max_examples=15)
@given(key=tex_keys, seed=seeds, wrap=wraps)
def test_corner_order_and_orientation_random_quads(mode, key, seed, wrap):
    mip = _mip(key, wrap)
    h, w, _ = key
    _check_relabel(mip, mixed_quads(30, w, h, seed=seed), mode)


@pytest.mark.parametrize("mode", ALL_MODES)
@settings(max_examples=80)
@given(key=tex_keys, corners=lattice_quads, denom=st.sampled_from([1, 2, 4, 8]), wrap=wraps)
@example(key=(64, 48, 4), corners=[(3, 1), (13, -17), (31, 0), (77, 0)], denom=1, wrap="repeat")  # found by hypothesis
@example(key=(16, 16, 3), corners=[(-30, 56), (-30, -30), (-30, 56), (45, 13)], denom=1, wrap="repeat")  # found by hypothesis
@example(key=(16, 16, 3), corners=[(1, 0), (0, 1), (1, 3), (-1, 1)], denom=1, wrap="repeat")  # found by hypothesis
@example(key=(16, 16, 3), corners=[(-1, 1), (0, 0), (-1, -1), (-8, 0)], denom=1, wrap="repeat")  # found by hypothesis
@example(key=(64, 48, 4), corners=[(-15, -16), (-15, -16), (25, 64), (29, 72)], denom=2,
         wrap="black")  # found by hypothesis: collinear corners, diagonals parallel but for rounding
def test_corner_order_and_orientation_lattice_quads(mode, key, corners, denom, wrap):
    """Corners on a texel lattice (grid lines, coincident and collinear corners
    are common): the tie rules must not depend on labels either."""
    mip = _mip(key, wrap)
    h, w, _ = key
    if mode in CENTRE_MODES:
        hypothesis.assume(not _diagonal_touches_corner(corners))
    q = (np.array(corners, np.float64) / denom / [w, h])[None]
    _check_relabel(mip, q, mode, tol=EWA_LUT_TOL if mode == "ewa" else TOL, touch=_diagonal_touches_corner(corners))


# Modes that sample at the footprint's centre: where the diagonals cross, or the
# corner mean where they do not. A corner lying exactly on the other diagonal
# is the rule's own discontinuity (crossing at an end point); which side the
# rounded test falls on depends on the labels, so such quads are left out.
CENTRE_MODES = {"nearest", "bilinear", "trilinear", "footprint_assembly", "ewa", "ffm_adaptive"}


def _diagonal_touches_corner(c):
    p = np.array(c, np.int64)
    d1, d2, e = p[2] - p[0], p[3] - p[1], p[1] - p[0]
    den = d1[0] * d2[1] - d1[1] * d2[0]
    if den == 0:
        return False
    t = e[0] * d2[1] - e[1] * d2[0]
    s = e[0] * d1[1] - e[1] * d1[0]
    return t in (0, den) or s in (0, den)


@pytest.mark.parametrize("mode", ALL_MODES)
@settings(max_examples=15)
@given(key=tex_keys, seed=seeds, ku=st.sampled_from([-3, -1, 1, 2, 10_000, -10_000]),
       kv=st.sampled_from([0, -2, 1, 10_000]))
def test_whole_period_shift_is_bit_identical_on_dyadic_quads(mode, key, seed, ku, kv):
    """Corners on a 2^-20 lattice survive the shift exactly, so after the
    core's own period shift the footprint is the same bits: every mode must
    give the same bits."""
    mip = _mip(key)
    h, w, _ = key
    q = np.round(mixed_quads(30, w, h, seed=seed) * 2**20) / 2**20
    for kw in mode_options(mode):
        a = ffmip.filter(mip, q, mode=mode, **kw)
        b = ffmip.filter(mip, q + [ku, kv], mode=mode, **kw)
        assert same_bits(a.colors, b.colors), (mode, kw)
        assert same_bits(a.level, b.level) and same_bits(a.path, b.path) and same_bits(a.texels, b.texels)


CONTINUOUS = ("bilinear", "trilinear", "footprint_assembly", "ewa", "reference", "supersample", "ffm_exact")


@pytest.mark.parametrize("mode", CONTINUOUS)
@settings(max_examples=10)
@given(key=tex_keys, seed=seeds)
def test_whole_period_shift_at_1e4_on_arbitrary_float64_quads(mode, key, seed):
    """Arbitrary float64 corners lose ~1e-12 when shifted to u = 1e4; modes
    continuous in the corners then agree to float32 precision."""
    mip = _mip(key)
    h, w, _ = key
    q = mixed_quads(30, w, h, seed=seed)
    a = ffmip.filter(mip, q, mode=mode)
    for shift in ([1e4, 0], [0, 1e4], [1e4, -1e4], [-7, 3]):
        b = ffmip.filter(mip, q + shift, mode=mode)
        assert np.abs(a.colors - b.colors).max() <= TOL, (mode, shift)
