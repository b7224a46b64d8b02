"""Each mode against the small numpy re-implementation in reference_impl.py,
written from the documented rules (not from the core's code)."""

from __future__ import annotations

import numpy as np
import pytest

import ffmip
from ffmip import tables as T

import reference_impl as R
from helpers import convex_quads, levels_of, mixed_quads, parallelograms, random_texture

WRAPS = ("repeat", "clamp", "black")
SIZES = [(37, 29), (16, 16), (3, 5), (1, 1)]


# ---- MIP levels --------------------------------------------------------------------


@pytest.mark.parametrize("h,w", [(3, 5), (7, 1), (1, 9), (13, 6), (33, 17), (64, 64), (1, 1)])
@pytest.mark.parametrize("channels", [1, 3, 4])
def test_mip_levels_follow_the_odd_size_rule(h, w, channels):
    tex = random_texture(h, w, channels, seed=h * 100 + w)
    mip = ffmip.MipMap(tex)
    ref = R.mip_levels(tex)
    assert mip.levels == len(ref)
    for l, want in enumerate(ref):
        assert mip.level_shape(l) == want.shape[:2]
        got = mip.level(l)
        assert got.dtype == np.float32 and got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=0, atol=2e-6)
        # the exact area weights keep the texture's mean at every level
        np.testing.assert_allclose(got.mean((0, 1)), tex.astype(np.float64).mean((0, 1)), atol=2e-6)
    assert mip.level_shape(mip.levels - 1) == (1, 1)


def test_level_zero_is_the_texture_and_2d_input_is_one_channel():
    tex = random_texture(5, 7, 1)[:, :, 0]
    mip = ffmip.MipMap(tex)
    assert mip.channels == 1
    assert np.array_equal(mip.level(0)[:, :, 0], tex)


# ---- Point, bilinear, trilinear, supersample ------------------------------------------


def _batch(h, w, n=150, seed=0):
    return mixed_quads(n, w, h, seed=seed)


@pytest.mark.parametrize("wrap", WRAPS)
@pytest.mark.parametrize("h,w", SIZES)
def test_nearest_bilinear_trilinear_match_numpy(wrap, h, w):
    tex = random_texture(h, w, 3, seed=w)
    mip = ffmip.MipMap(tex, wrap)
    levels = levels_of(mip)
    q = _batch(h, w, seed=h)
    rn = ffmip.filter(mip, q, mode="nearest")
    rb = ffmip.filter(mip, q, mode="bilinear")
    rt = ffmip.filter(mip, q, mode="trilinear")
    for k in range(len(q)):
        qk = R.period_shift(q[k], wrap, wrap)
        c = R.footprint_center(qk)
        # nearest: skip centres within rounding of a texel boundary
        x, y = c[0] * w, c[1] * h
        if min(abs(x - round(x)), abs(y - round(y))) > 1e-9:
            np.testing.assert_array_equal(rn.colors[k], R.nearest(levels[0], qk, wrap, wrap).astype(np.float32))
        np.testing.assert_allclose(rb.colors[k], R.bilinear(levels[0], c, wrap, wrap), atol=1e-6)
        col, lam = R.trilinear(levels, qk, wrap, wrap)
        np.testing.assert_allclose(rt.colors[k], col, atol=1e-5)
        assert rt.level[k] == pytest.approx(lam, abs=1e-5)
    assert (rn.texels == 1).all() and (rb.texels == 4).all()
    assert np.isin(rt.texels, [4, 8]).all()
    frac = rt.level != np.floor(rt.level)
    assert (rt.texels[frac] == 8).all() and (rt.texels[~frac] == 4).all()
    assert (rn.path == int(ffmip.FilterPath.NEAREST)).all()
    assert (rb.path == int(ffmip.FilterPath.BILINEAR)).all()
    assert (rt.path == int(ffmip.FilterPath.TRILINEAR)).all()


def test_trilinear_level_is_exact_at_powers_of_two():
    """Trilinear's log2 is computed from the bits of q^2: a square of 2^k
    texels must land exactly on level k (one level read, four texels), and
    sizes in between within float precision of 0.5 log2(q^2)."""
    tex = random_texture(256, 256, 4, seed=5)
    mip = ffmip.MipMap(tex)
    sides = np.concatenate([2.0 ** np.arange(0, 9), np.geomspace(1.01, 250, 200)])
    centre = np.array([0.3, 0.6])
    unit = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    q = centre + unit[None] * (sides[:, None, None] / 256)
    r = ffmip.filter(mip, q, mode="trilinear")
    want = np.minimum(np.log2(sides), mip.levels - 1)
    np.testing.assert_array_equal(r.level[:9], want[:9].astype(np.float32))
    assert (r.texels[:9] == 4).all()
    np.testing.assert_allclose(r.level, want, rtol=0, atol=1e-6)


@pytest.mark.parametrize("wrap", WRAPS)
@pytest.mark.parametrize("n", [1, 3, 8])
def test_supersample_matches_numpy(wrap, n):
    h, w = 23, 31
    tex = random_texture(h, w, 2, seed=3)
    mip = ffmip.MipMap(tex, wrap)
    q = _batch(h, w, n=60, seed=5)
    r = ffmip.filter(mip, q, mode="supersample", supersample=n)
    for k in range(len(q)):
        want = R.supersample(mip.level(0), R.period_shift(q[k], wrap, wrap), n, wrap, wrap)
        np.testing.assert_allclose(r.colors[k], want, atol=2e-6)


# ---- Exact box mean -------------------------------------------------------------------


@pytest.mark.parametrize("wrap", WRAPS)
@pytest.mark.parametrize("h,w", SIZES)
def test_reference_matches_polygon_clipping_on_convex_quads(wrap, h, w):
    tex = random_texture(h, w, 4, seed=h + w)
    mip = ffmip.MipMap(tex, wrap)
    q = convex_quads(80, w, h, seed=11, size=(0.2, 12.0), centre=(-0.5, 1.5))
    r = ffmip.filter(mip, q, mode="reference")
    assert (r.path == int(ffmip.FilterPath.REFERENCE)).all()
    for k in range(len(q)):
        np.testing.assert_allclose(r.colors[k], R.box_mean(mip.level(0), q[k], wrap, wrap), atol=2e-6)


def test_reference_matches_polygon_clipping_on_bow_ties():
    h, w = 19, 21
    tex = random_texture(h, w, 2, seed=9)
    mip = ffmip.MipMap(tex)
    rng = np.random.default_rng(4)
    c = rng.uniform(0, 1, (40, 1, 2))
    s = rng.uniform(1, 8, (40, 1, 1)) / [w, h]
    # a square with corners 2 and 3 swapped crosses itself
    q = c + np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]]) * s * rng.uniform(0.6, 1.4, (40, 4, 2))
    r = ffmip.filter(mip, q, mode="reference")
    for k in range(len(q)):
        assert len(R.quad_lobes(q[k] * [w, h])) == 2
        np.testing.assert_allclose(r.colors[k], R.box_mean(mip.level(0), q[k]), atol=2e-6)


def _rect(u0, v0, u1, v1):
    return np.array([[[u0, v0], [u1, v0], [u1, v1], [u0, v1]]], np.float64)


# texture 4 x 4, t[j, i] = 10 j + i: hand-computed area means of rectangles
HAND = [
    # (u0, v0, u1, v1) in level-0 texels, wrap, expected
    ((0.5, 1, 2.5, 2), "repeat", (0.5 * 10 + 11 + 0.5 * 12) / 2),  # 11
    ((0, 0, 4, 4), "repeat", 16.5),  # whole texture: mean of 0..33 grid
    ((1, 1, 2, 2), "clamp", 11.0),  # exactly one texel
    ((1.25, 2.5, 1.75, 3.5), "repeat", (21 + 31) / 2),  # half in each of two rows
    ((-0.5, 0, 0.5, 1), "repeat", (3 + 0) / 2),  # across the u seam
    ((0, -0.5, 1, 0.5), "repeat", (30 + 0) / 2),  # across the v seam
    ((-1.5, 2, 0.5, 3), "clamp", 20.0),  # clamp continues the edge texel
    ((3.5, 0, 5.5, 1), "clamp", 3.0),
    ((-1, 3, 1, 4), "black", 30 / 2),  # black: zero outside, area still counts
    ((0, 0, 3, 1), "black", 1.0),
    ((2, 1, 6, 2), "repeat", (12 + 13 + 10 + 11) / 4),  # a whole period in u
    ((-4, 0, 8, 8), "repeat", 16.5),  # 3 x 2 whole periods: the texture's mean
    ((1, -40, 2, 40), "repeat", 16.0),  # 20 periods of column 1 (mean of 1, 11, 21, 31)
]


@pytest.mark.parametrize("rect,wrap,expected", HAND)
def test_reference_equals_hand_computation_on_rectangles(rect, wrap, expected):
    j, i = np.mgrid[0:4, 0:4]
    tex = (10 * j + i).astype(np.float32)
    mip = ffmip.MipMap(tex, wrap)
    u0, v0, u1, v1 = (np.array(rect) / 4.0).tolist()
    for q in (_rect(u0, v0, u1, v1), _rect(u0, v0, u1, v1)[:, ::-1]):
        r = ffmip.filter(mip, q, mode="reference")
        assert r.colors[0, 0] == pytest.approx(expected, abs=1e-5)
    assert R.box_mean(mip.level(0), _rect(u0, v0, u1, v1)[0], wrap, wrap)[0] == pytest.approx(expected, abs=1e-9)


def test_reference_on_a_rectangle_of_a_smooth_texture_integrates_exactly():
    # t(i, j) = i on a 64-wide texture: the mean over [x0, x1] is the mean of the
    # cell values weighted by overlap, computed here in closed form.
    tex = np.tile(np.arange(64, dtype=np.float32)[None, :], (8, 1))
    mip = ffmip.MipMap(tex, "clamp")
    x0, x1 = 10.25, 20.75
    want = sum(max(0, min(c + 1, x1) - max(c, x0)) * c for c in range(64)) / (x1 - x0)
    r = ffmip.filter(mip, _rect(x0 / 64, 0.1, x1 / 64, 0.7), mode="reference")
    assert r.colors[0, 0] == pytest.approx(want, abs=1e-4)


def test_supersample_converges_to_reference():
    # smooth enough that bilinear reconstruction and the box texture agree to
    # ~1e-5 over footprints of 8..40 texels: the sampling error dominates
    size = 256
    y, x = np.mgrid[0:size, 0:size] + 0.5
    tex = (0.5 + 0.25 * np.sin(2 * np.pi * x / size) * np.cos(2 * np.pi * y / size)
           + 0.2 * np.sin(2 * np.pi * (x + 2 * y) / size))[:, :, None].astype(np.float32)
    mip = ffmip.MipMap(tex)
    q = parallelograms(300, size, size, size=(8.0, 40.0), aspect=(1.0, 4.0), seed=3)
    ref = ffmip.filter(mip, q, mode="reference").colors[:, 0].astype(np.float64)
    errors = []
    for n in (1, 2, 4, 8, 16, 32):
        s = ffmip.filter(mip, q, mode="supersample", supersample=n).colors[:, 0]
        errors.append(float(np.sqrt(np.mean((s - ref) ** 2))))
    assert all(e1 < 0.5 * e0 for e0, e1 in zip(errors, errors[1:])), errors
    assert errors[-1] < 5e-5, errors


# ---- FFM -----------------------------------------------------------------------------


def _ffm_cases():
    for M in (8, 16, 32, 64):
        for snapping in ("midpoint", "integer"):
            yield M, snapping


@pytest.mark.parametrize("M,snapping", list(_ffm_cases()))
@pytest.mark.parametrize("wrap", ["repeat", "black"])
def test_ffm_float_weights_match_numpy_reimplementation(M, snapping, wrap):
    h, w = 64, 48
    tex = random_texture(h, w, 2, seed=M)
    mip = ffmip.MipMap(tex, wrap)
    levels = levels_of(mip)
    q = mixed_quads(120, w, h, seed=M + len(snapping))
    r = ffmip.filter(mip, q, mode="ffm", M=M, snapping=snapping, weights="float")
    mism = []  # (pixel, what, got, numpy's), every difference, reported together
    for k in range(len(q)):
        d = R.ffm(levels, q[k], M, snapping, "float", wrap, wrap)
        path = ffmip.FilterPath(int(r.path[k])).name
        if path != d["path"]:
            mism.append((k, "path", path, d["path"]))
        if r.level[k] != d["level"]:
            mism.append((k, "level", float(r.level[k]), d["level"]))
        if d["texels"] is not None and r.texels[k] != d["texels"]:
            mism.append((k, "texels", int(r.texels[k]), d["texels"]))
        if np.abs(r.colors[k] - d["color"]).max() > 1e-5:
            mism.append((k, "colour", r.colors[k].tolist(), d["color"].tolist(), q[k].tolist()))
    assert not mism, f"{len(mism)} differences in {len({m[0] for m in mism})} of {len(q)} pixels, first: {mism[:3]}"


@pytest.mark.parametrize("M", [8, 16, 64])
@pytest.mark.parametrize("width", [0.5, 1.0])
def test_ffm_midline_width_matches_numpy(M, width):
    """midline_width: footprints narrower than it at FFM's level take the mean
    along their midline (FFM_MIDLINE), the others FFM as before, bit for bit."""
    h, w = 64, 48
    tex = random_texture(h, w, 3, seed=M + 7)
    mip = ffmip.MipMap(tex, "repeat")
    levels = levels_of(mip)
    q = np.concatenate([mixed_quads(80, w, h, seed=M), convex_quads(80, w, h, seed=M, size=(0.2, 4.0), aspect=(4.0, 64.0))])
    r = ffmip.filter(mip, q, mode="ffm", M=M, weights="float", midline_width=width)
    plain = ffmip.filter(mip, q, mode="ffm", M=M, weights="float")
    thin = r.path == int(ffmip.FilterPath.FFM_MIDLINE)
    assert 5 <= thin.sum() <= len(q) - 5, "the set must have thin and wide footprints"
    np.testing.assert_array_equal(r.colors[~thin], plain.colors[~thin])
    for k in range(len(q)):
        d = R.ffm(levels, q[k], M, "midpoint", "float", "repeat", "repeat", midline_width=width)
        assert ffmip.FilterPath(int(r.path[k])).name == d["path"], k
        assert r.level[k] == d["level"]
        np.testing.assert_allclose(r.colors[k], d["color"], atol=2e-5)


@pytest.mark.parametrize("M,snapping", list(_ffm_cases()))
def test_ffm_byte_weights_match_numpy_reimplementation(M, snapping):
    """The level, snap, split and normalisation re-derived; the bytes taken from
    the core's table (their rounding is tested against clipping separately)."""
    h, w = 40, 56
    tex = random_texture(h, w, 3, seed=M + 1)
    mip = ffmip.MipMap(tex, "repeat")
    levels = levels_of(mip)
    q = mixed_quads(120, w, h, seed=M * 3)
    r = ffmip.filter(mip, q, mode="ffm", M=M, snapping=snapping, weights="byte")
    cache = {}

    def byte_table(a, b):
        if (a, b) not in cache:
            cache[a, b] = T.table_weights(M, snapping, a, b, "byte").astype(np.float64)
        return cache[a, b]

    weighted = 0  # pixels whose colour was compared with the byte-weighted sum
    for k in range(len(q)):
        d = R.ffm(levels, q[k], M, snapping, "float", "repeat", "repeat")
        assert r.level[k] == d["level"]
        if d["path"] == "LEVEL_FALLBACK":
            assert int(r.path[k]) == int(ffmip.FilterPath.LEVEL_FALLBACK)
            continue
        a, b = d["shape"] if "shape" in d else R.plan(levels, R.period_shift(q[k], "repeat", "repeat") * [w, h], M, snapping, True)[1:]
        tab = byte_table(a, b)
        ws = np.zeros(M)
        for i, j, kk in d["tris"]:
            if i != j and j != kk:
                ws += tab[R.triple_index(i, j, kk)]
        if not (ws > 0).any():
            assert int(r.path[k]) == int(ffmip.FilterPath.FFM_COLLAPSED)
            continue
        assert int(r.path[k]) == int(ffmip.FilterPath.FFM)
        l = d["level"]
        qs = R.period_shift(q[k], "repeat", "repeat")
        hl, wl = levels[l].shape[:2]
        gx, gy, x0, y0, _, _ = R.snap(qs * [w, h] * [wl / w, hl / h], snapping, a, b)
        want = sum(ws[t] * R.texel(levels[l], x0 + t % a, y0 + t // a, "repeat", "repeat") for t in range(M)) / ws.sum()
        np.testing.assert_allclose(r.colors[k], want, atol=1e-5)
        weighted += 1
    assert weighted > len(q) // 2, weighted


@pytest.mark.parametrize("window", ["eq11", "fit"])
@pytest.mark.parametrize("M", [8, 16, 64])
@pytest.mark.parametrize("wrap", WRAPS)
def test_ffm_exact_matches_numpy_coverage(window, M, wrap):
    h, w = 64, 48
    tex = random_texture(h, w, 2, seed=7)
    mip = ffmip.MipMap(tex, wrap)
    levels = levels_of(mip)
    q = convex_quads(80, w, h, seed=M, size=(0.5, 20.0), centre=(-0.3, 1.3))
    r = ffmip.filter(mip, q, mode="ffm_exact", M=M, exact_window=window)
    checked = 0
    for k in range(len(q)):
        d = R.ffm_exact(levels, q[k], M, window, wrap, wrap)
        if d is None:
            assert int(r.path[k]) == int(ffmip.FilterPath.LEVEL_FALLBACK)
            continue
        assert int(r.path[k]) == int(ffmip.FilterPath.FFM_EXACT)
        assert r.level[k] == d[1]
        np.testing.assert_allclose(r.colors[k], d[0], atol=2e-6)
        checked += 1
    assert checked > len(q) // 2


# The defaults (the paper's distribution), the rule before two_window_limit
# (every distorted footprint tried with two windows), and one between.
@pytest.mark.parametrize("limits", [{}, {"isotropy_limit": 2.0, "two_window_limit": 1.0},
                                    {"isotropy_limit": 4.0, "two_window_limit": 12.0}])
def test_ffm_adaptive_follows_the_documented_policy(limits):
    opts = ffmip.FilterOptions(**limits)
    iso, two = opts.isotropy_limit, opts.two_window_limit
    h = w = 128
    tex = random_texture(h, w, 3, seed=1)
    mip = ffmip.MipMap(tex)
    q = np.concatenate([
        parallelograms(100, w, h, size=(0.1, 0.8), aspect=(1, 1.2), seed=1),  # magnified
        parallelograms(100, w, h, size=(2, 10), aspect=(1, 1.3), seed=2),  # isotropic
        parallelograms(300, w, h, size=(1, 4), aspect=(3, 48), seed=3),  # distorted
    ])
    res = {m: ffmip.filter(mip, q, mode=m, **limits) for m in ("bilinear", "trilinear", "ffm_adaptive")}
    one = ffmip.filter(mip, q, mode="ffm_adaptive", two_windows=False, **limits)
    fixed = ffmip.filter(mip, q, mode="ffm")
    r = res["ffm_adaptive"]
    P = ffmip.FilterPath
    for k in range(len(q)):
        r1, r2 = R.derivatives(R.period_shift(q[k], "repeat", "repeat"))
        qq = max(np.hypot(*(r1 * [w, h])), np.hypot(*(r2 * [w, h])))
        area = R.polygon_area(q[k] * [w, h])
        path = int(r.path[k])
        if not qq > 1:
            assert path == int(P.BILINEAR)
            assert np.array_equal(r.colors[k], res["bilinear"].colors[k])
        elif qq * qq <= iso * area * (1 - 1e-9):
            assert path == int(P.TRILINEAR)
            assert np.array_equal(r.colors[k], res["trilinear"].colors[k])
        elif qq * qq > iso * area * (1 + 1e-9):
            assert path in (int(P.FFM), int(P.FFM_COLLAPSED), int(P.FFM_TWO_WINDOWS), int(P.LEVEL_FALLBACK))
            if qq * qq <= two * area * (1 - 1e-9):
                assert path != int(P.FFM_TWO_WINDOWS)
            if path == int(P.FFM_TWO_WINDOWS):
                # 16 texels a window, or the cells a collapsed half covers
                # (at most (a + 1)(b + 1) <= 27 for M = 16)
                assert 0 < r.texels[k] <= 2 * 27 and r.level[k] < fixed.level[k]
            else:
                assert np.array_equal(r.colors[k], fixed.colors[k]) and r.texels[k] == fixed.texels[k]
            # without two windows it is plain FFM
            assert np.array_equal(one.colors[k], fixed.colors[k])
    paths = set(r.path.tolist())
    assert {int(P.BILINEAR), int(P.TRILINEAR), int(P.FFM)} <= paths
    assert int(P.FFM_TWO_WINDOWS) in paths


def test_paper_premise_matches_border_count_of_the_split():
    h = w = 64
    mip = ffmip.MipMap(random_texture(h, w, 1))
    levels = levels_of(mip)
    q = mixed_quads(300, w, h, seed=21)
    for M in (16, 32):
        got = ffmip.paper_premise(mip, q, M=M)
        for k in range(len(q)):
            d = R.ffm(levels, q[k], M, "midpoint", "float")
            if d["path"] == "LEVEL_FALLBACK":
                assert got[k] == 2
                continue
            a, b = d.get("shape") or R.plan(levels, R.period_shift(q[k], "repeat", "repeat") * [w, h], M, "midpoint", True)[1:]
            miss = False
            for tri in d["tris"]:
                if len(set(tri)) < 3:
                    continue
                border = sum(p % a in (0, a - 1) or p // a in (0, b - 1) for p in tri)
                miss |= border < 2
            assert got[k] == int(miss), (k, d["tris"], (a, b))
        # the set holds footprints where the premise holds and where it fails
        assert {0, 1} <= set(got.tolist()), np.unique(got)


@pytest.mark.parametrize("wrap", WRAPS)
@pytest.mark.parametrize("max_probes", [1, 4, 16])
def test_footprint_assembly_matches_numpy(wrap, max_probes):
    h, w = 64, 96
    tex = random_texture(h, w, 2, seed=5)
    mip = ffmip.MipMap(tex, wrap)
    levels = levels_of(mip)
    rng = np.random.default_rng(6)
    kites = []  # mirror-image derivative vectors (w, m) and (-w, m): the rhombus tie
    for _ in range(30):
        c = rng.integers(0, 64, 2) / 2
        hw, lo, hi = rng.integers(1, 16, 3) / 4
        kites.append(c + np.array([(0, -lo), (hw, 0), (0, hi), (-hw, 0)]))
    q = np.concatenate([parallelograms(100, w, h, size=(0.5, 8), aspect=(1, 20), seed=4, centre=(-0.2, 1.2)),
                        convex_quads(60, w, h, seed=5), np.array(kites) / [w, h]])
    r = ffmip.filter(mip, q, mode="footprint_assembly", fa_max_probes=max_probes)
    for k in range(len(q)):
        col, lam, probes = R.footprint_assembly(levels, R.period_shift(q[k], wrap, wrap), max_probes, wrap, wrap)
        np.testing.assert_allclose(r.colors[k], col, atol=2e-5)
        assert r.level[k] == pytest.approx(lam, abs=1e-5)
        assert r.texels[k] <= 8 * probes
    assert (r.path == int(ffmip.FilterPath.FOOTPRINT_ASSEMBLY)).all()


def test_footprint_assembly_probe_count_rounds_as_log2_near_sqrt2():
    """N = 2^round(log2(long / width)) where the side ratio lies within a few
    thousand units in the last place of sqrt(2) 2^k: there the lanes' exponent
    rule hands the rounding to std::log2 (as Python's math.log2, the same libm).
    Axis-aligned rectangles of exact UV sides, magnified (level 0, no blend), so
    that texels = 4 N."""
    import math

    size, width, max_probes = 64, 0.5, 16  # texels
    q, want = [], []
    for k in (1, 2, 3):
        for ulps in list(range(-6000, 6001, 500)) + list(range(-8, 9)):
            x0, y0 = 0.25, 0.5
            side = width * math.sqrt(2) * 2.0**k * (1 + ulps * 2.0**-52)
            a = ((x0 + side / size) - x0) * size  # the sides in level-0 texels, as the core gets them
            b = ((y0 + width / size) - y0) * size
            long_len = math.sqrt(a * a)
            ratio = long_len / (abs(a * b) / long_len)
            lg = math.log2(ratio)
            n = min(2 ** (int(lg) + (lg - int(lg) >= 0.5)), max_probes)  # std::round: halves away from zero
            q.append([(x0, y0), (x0 + side / size, y0), (x0 + side / size, y0 + width / size), (x0, y0 + width / size)])
            want.append(4 * n)
    mip = ffmip.MipMap(random_texture(size, size, 1, seed=3))
    r = ffmip.filter(mip, np.array(q), mode="footprint_assembly", fa_max_probes=max_probes)
    assert (r.level == 0).all()
    np.testing.assert_array_equal(r.texels, want)


@pytest.mark.parametrize("wrap_u,wrap_v", [("repeat", "clamp"), ("black", "repeat"), ("clamp", "black")])
def test_per_axis_wrap_matches_numpy(wrap_u, wrap_v):
    h, w = 13, 22
    tex = random_texture(h, w, 2, seed=8)
    mip = ffmip.MipMap(tex, wrap_u=wrap_u, wrap_v=wrap_v)
    levels = levels_of(mip)
    q = convex_quads(60, w, h, seed=9, size=(0.3, 8.0), centre=(-0.4, 1.4))
    rb = ffmip.filter(mip, q, mode="bilinear")
    rr = ffmip.filter(mip, q, mode="reference")
    rf = ffmip.filter(mip, q, mode="ffm", weights="float")
    for k in range(len(q)):
        qs = R.period_shift(q[k], wrap_u, wrap_v)
        np.testing.assert_allclose(rb.colors[k], R.bilinear(levels[0], R.footprint_center(qs), wrap_u, wrap_v),
                                   atol=1e-6)
        np.testing.assert_allclose(rr.colors[k], R.box_mean(levels[0], q[k], wrap_u, wrap_v), atol=2e-6)
        np.testing.assert_allclose(rf.colors[k], R.ffm(levels, q[k], 16, "midpoint", "float", wrap_u, wrap_v)["color"],
                                   atol=1e-5)


@pytest.mark.parametrize("mode", ["ffm", "ffm_exact", "ffm_adaptive"])
def test_footprints_too_large_for_any_window_fall_back_to_trilinear(mode):
    """Path.LEVEL_FALLBACK: the window cannot hold the footprint even at the top
    level (or ffm_exact's window would exceed 4096 cells): trilinear's result."""
    h, w = 16, 16
    mip = ffmip.MipMap(random_texture(h, w, 3, seed=1))
    rng = np.random.default_rng(3)
    c = rng.uniform(0, 1, (50, 1, 2))
    # squares 4..60 periods wide (ffm_exact: 80..200, past its 4096-cell
    # window); ffm_adaptive sends footprints up to isotropy_limit (default 12)
    # to trilinear itself, so 1:16 rectangles
    size = rng.uniform(40, 100, (50, 1, 1)) if mode == "ffm_exact" else rng.uniform(2, 30, (50, 1, 1))
    shape = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * ([16, 1] if mode == "ffm_adaptive" else [1, 1])
    q = c + shape * size
    r = ffmip.filter(mip, q, mode=mode)
    tri = ffmip.filter(mip, q, mode="trilinear")
    fb = r.path == int(ffmip.FilterPath.LEVEL_FALLBACK)
    assert fb.sum() > 25, np.unique(r.path)
    assert np.array_equal(r.colors[fb], tri.colors[fb]) and np.array_equal(r.level[fb], tri.level[fb])


def test_paper_premise_reports_invalid_corners_as_no_lookup():
    mip = ffmip.MipMap(random_texture(16, 16, 1))
    q = np.array([[[0.1, 0.1], [0.3, 0.1], [0.3, 0.2], [np.nan, 0.2]]])
    assert ffmip.paper_premise(mip, q).tolist() == [2]


@pytest.mark.parametrize("wrap", WRAPS)
@pytest.mark.parametrize("cap", [1.0, 4.0, 16.0])
def test_ewa_matches_numpy(wrap, cap):
    h, w = 48, 40
    tex = random_texture(h, w, 2, seed=6)
    mip = ffmip.MipMap(tex, wrap)
    levels = levels_of(mip)
    q = np.concatenate([parallelograms(60, w, h, size=(0.3, 6), aspect=(1, 30), seed=7, centre=(-0.2, 1.2)),
                        convex_quads(30, w, h, seed=8)])
    r = ffmip.filter(mip, q, mode="ewa", ewa_max_anisotropy=cap)
    bad = []
    for k in range(len(q)):
        col, lam = R.ewa(levels, R.period_shift(q[k], wrap, wrap), cap, wrap, wrap)
        if np.abs(r.colors[k] - col).max() > 2e-5 or abs(r.level[k] - lam) > 1e-5:
            bad.append((k, r.colors[k].tolist(), col.tolist()))
    assert not bad, f"{len(bad)} of {len(q)} differ, first {bad[0]}"
