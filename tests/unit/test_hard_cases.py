"""Hard cases: degenerate, huge, tiny, seam-crossing and self-intersecting
footprints, tiny textures, grid-line corners, non-finite input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import ffmip

import reference_impl as R
from helpers import ALL_MODES, levels_of, random_texture

P = ffmip.FilterPath
VALID_PATHS = {int(p) for p in P.__members__.values()}


def _uv(q_texels, w, h):
    return np.asarray(q_texels, np.float64) / [w, h]


def hard_quads(w: int, h: int) -> dict[str, np.ndarray]:
    """Named batches of footprints, UV, for a w x h texture."""
    rng = np.random.default_rng(0)
    c = rng.uniform(0, 1, (20, 1, 2))
    t = np.array([w, h], np.float64)
    cases = {}
    cases["point"] = np.repeat(c, 4, axis=1)
    cases["segment_pairs"] = np.concatenate([np.repeat(c, 2, 1), np.repeat(c + 3 / t, 2, 1)], 1)
    d = rng.normal(0, 1, (20, 1, 2)) * 5 / t
    cases["collinear"] = c + d * np.array([0.0, 0.3, 1.0, 0.6])[None, :, None]
    cases["collinear_reversing"] = c + d * np.array([0.0, 1.0, 0.2, 0.8])[None, :, None]
    n = np.stack([-d[..., 1], d[..., 0]], -1)
    cases["needle"] = c + d * np.array([0, 1, 1, 0])[None, :, None] * 8 + n * np.array([0, 0, 1e-7, 1e-7])[None, :, None]
    cases["needle_huge"] = c + d * np.array([0, 1, 1, 0])[None, :, None] * 400 + n * np.array([0, 0, 1e-4, 1e-4])[None, :, None]
    sq = np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]], np.float64)  # bow-tie order
    cases["bow_tie"] = c + sq[None] * rng.uniform(0.5, 6, (20, 1, 1)) / t
    cases["bow_tie_thin"] = c + sq[None] * np.array([6.0, 0.01]) / t
    box = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], np.float64)
    cases["larger_than_texture"] = c + box[None] * rng.uniform(1, 6, (20, 1, 1))
    cases["many_periods_needle"] = c + np.array([[0, 0], [30, 0.01], [30, 0.02], [0, 0.01]])[None]
    cases["sub_texel"] = c + box[None] * 1e-4 / t
    cases["sub_texel_tiny"] = c + box[None] * 1e-12
    cases["seam_u"] = np.array([1.0, 0.5]) + box[None] * rng.uniform(0.3, 3, (20, 1, 1)) / t
    cases["seam_corner"] = np.array([1.0, 1.0]) + box[None] * rng.uniform(0.3, 3, (20, 1, 1)) / t
    cases["seam_negative"] = np.array([0.0, 0.0]) + box[None] * rng.uniform(0.3, 3, (20, 1, 1)) / t
    cases["grid_corners"] = np.round(c * t) / t + box[None] * rng.integers(1, 4, (20, 1, 1)) / t
    cases["concave"] = c + np.array([[0, 0], [4, 0], [1, 1], [0, 4]])[None] / t
    cases["far_repeat"] = c + 1e4 + box[None] * 3 / t
    cases["outside"] = c + np.array([3.0, -2.0]) + box[None] * 3 / t
    return cases


TEXTURES = [(1, 1, 1), (3, 5, 4), (5, 3, 2), (16, 16, 3), (37, 64, 1)]


@pytest.mark.parametrize("h,w,ch", TEXTURES)
@pytest.mark.parametrize("wrap", ["repeat", "clamp", "black"])
def test_hard_case_battery_gives_finite_in_range_results(h, w, ch, wrap):
    tex = random_texture(h, w, ch, seed=h * w)
    mip = ffmip.MipMap(tex, wrap)
    lo = min(float(tex.min()), 0.0) if wrap == "black" else float(tex.min())
    hi = float(tex.max())
    cases = hard_quads(w, h)
    batch = np.concatenate(list(cases.values()))
    names = list(itertools.chain.from_iterable([k] * len(v) for k, v in cases.items()))
    configs = [(m, {}) for m in ALL_MODES]
    configs += [("ffm", dict(M=M, snapping=s, weights=wt)) for M in (8, 64) for s in ("midpoint", "integer")
                for wt in ("byte", "float")]
    configs += [("ffm_adaptive", dict(M=M, snapping=s)) for M in (8, 64) for s in ("midpoint", "integer")]
    configs += [("ffm_exact", dict(M=M, exact_window=x)) for M in (8, 64) for x in ("eq11", "fit")]
    failures = []
    for mode, kw in configs:
        r = ffmip.filter(mip, batch, mode=mode, **kw)
        assert r.colors.shape == (len(batch), ch) and r.colors.dtype == np.float32
        for k in range(len(batch)):
            col = r.colors[k]
            ok = (np.isfinite(col).all() and np.isfinite(r.level[k]) and r.texels[k] >= 0
                  and int(r.path[k]) in VALID_PATHS and int(r.path[k]) != int(P.INVALID)
                  and (col >= lo - 1e-5).all() and (col <= hi + 1e-5).all()
                  and 0 <= r.level[k] <= mip.levels - 1)
            if not ok:
                failures.append((mode, kw, names[k], batch[k].tolist(), col.tolist(), float(r.level[k]),
                                 int(r.path[k])))
    kinds = sorted({(f[0], f[2]) for f in failures})
    assert not failures, f"{len(failures)} bad results in (mode, case) {kinds}; first: {failures[0]}"


@pytest.mark.parametrize("mode", ALL_MODES)
def test_zero_area_footprints_are_handled_as_documented(mode):
    tex = random_texture(16, 16, 2, seed=1)
    mip = ffmip.MipMap(tex, "clamp")
    point = _uv([[5.3, 7.7]] * 4, 16, 16)[None]
    r = ffmip.filter(mip, point, mode=mode)
    assert np.isfinite(r.colors).all()
    if mode == "reference":
        # the limit of the box mean: the texel under the point
        assert int(r.path[0]) == int(P.DEGENERATE)
        np.testing.assert_allclose(r.colors[0], tex[7, 5], atol=1e-6)
    seg = _uv([[2.5, 3.5], [6.5, 3.5], [6.5, 3.5], [2.5, 3.5]], 16, 16)[None]
    r = ffmip.filter(mip, seg, mode="reference")
    # length-weighted mean along row 3, x in [2.5, 6.5]
    want = (0.5 * tex[3, 2] + tex[3, 3] + tex[3, 4] + tex[3, 5] + 0.5 * tex[3, 6]) / 4
    np.testing.assert_allclose(r.colors[0], want, atol=1e-6)


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "black"])
def test_reference_of_zero_area_quads_is_the_mean_along_their_edges(wrap):
    """reference.cpp: a quad with no area is the length-weighted mean along its
    four edges (collinear quads, V shapes, points)."""
    h, w = 16, 20
    tex = random_texture(h, w, 3, seed=5)
    mip = ffmip.MipMap(tex, wrap)
    rng = np.random.default_rng(8)
    quads = []
    for _ in range(30):
        a, d = rng.uniform(-3, 23, 2), rng.normal(0, 6, 2)
        quads.append([a, a + d * rng.uniform(0, 1), a + d, a + d * rng.uniform(-0.5, 1.5)])  # collinear
        b = rng.uniform(-3, 23, 2)
        quads.append([a, b, a, a + d])  # V: corners 0 and 2 coincide
        quads.append([a, a, a, a])  # point
    quads.append([(2.5, 10.5), (2.5, 2.5), (2.5, 10.5), (10.5, 6.5)])
    q = np.array(quads, np.float64)
    r = ffmip.filter(mip, q / [w, h], mode="reference")
    assert (r.path == int(P.DEGENERATE)).all()
    for k in range(len(q)):
        np.testing.assert_allclose(r.colors[k], R.edge_mean(tex, R.period_shift(q[k] / [w, h], wrap, wrap) * [w, h],
                                                            wrap, wrap), atol=2e-6)


@pytest.mark.parametrize("mode", ALL_MODES)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_corners_give_zero_and_invalid(mode, bad):
    mip = ffmip.MipMap(random_texture(8, 8, 3))
    good = np.array([[0.2, 0.2], [0.5, 0.2], [0.5, 0.6], [0.2, 0.6]])
    batch = np.repeat(good[None], 10, axis=0)
    for k in range(8):
        batch[k, k // 2, k % 2] = bad
    batch[8] = bad
    r = ffmip.filter(mip, batch, mode=mode)
    alone = ffmip.filter(mip, good[None], mode=mode)
    for k in range(9):
        assert int(r.path[k]) == int(P.INVALID)
        assert (r.colors[k] == 0).all() and r.level[k] == 0 and r.texels[k] == 0
    assert np.array_equal(r.colors[9], alone.colors[0]) and r.path[9] == alone.path[0]


LIMIT_MODES = ["nearest", "ffm", "reference"]


@pytest.mark.parametrize("mode", LIMIT_MODES)
def test_corners_beyond_the_coordinate_limit_are_invalid(mode):
    # footprint.h: a corner beyond 2^28 level-0 texels from the origin is
    # invalid (texel indices would come close to overflowing int)
    mip = ffmip.MipMap(random_texture(8, 8, 1), "clamp")
    x = 2.0**29 / 8
    q = np.array([[[0.1, 0.1], [x, 0.1], [x, 0.5], [0.1, 0.5]]])
    r = ffmip.filter(mip, q, mode=mode)
    assert int(r.path[0]) == int(P.INVALID) and r.colors[0, 0] == 0


@pytest.mark.parametrize("mode", LIMIT_MODES)
def test_corners_inside_the_coordinate_limit_are_valid(mode):
    """A 1-texel quad 2^27 texels out under clamp: every corner lies within the
    documented 2^28, so it reads the edge texels, not INVALID."""
    tex = random_texture(2, 8192, 1, seed=3)
    mip = ffmip.MipMap(tex, "clamp")
    x = 2.0**27 / 8192
    q = np.array([[[x, 0.2], [x + 1 / 8192, 0.2], [x + 1 / 8192, 0.7], [x, 0.7]]])
    r = ffmip.filter(mip, q, mode=mode)
    assert int(r.path[0]) != int(P.INVALID), ffmip.FilterPath(int(r.path[0]))
    assert tex[:, -1, 0].min() - 1e-6 <= r.colors[0, 0] <= tex[:, -1, 0].max() + 1e-6


@pytest.mark.parametrize("mode", LIMIT_MODES)
@pytest.mark.parametrize("u", [1e4, -3e4])
def test_repeat_far_from_the_origin_on_a_large_texture(mode, u):
    """Issue 2: results do not depend on whole-period shifts, also at u = 1e4.
    On an 8192-wide texture u = 3e4 is 2.5e8 texels, inside 2^28."""
    tex = random_texture(2, 8192, 1, seed=4)
    mip = ffmip.MipMap(tex, "repeat")
    q = np.array([[[0.3, 0.2], [0.3 + 4 / 8192, 0.2], [0.3 + 4 / 8192, 0.7], [0.3, 0.7]]])
    a = ffmip.filter(mip, q, mode=mode)
    b = ffmip.filter(mip, q + [u, 0], mode=mode)
    assert int(b.path[0]) == int(a.path[0]), (ffmip.FilterPath(int(a.path[0])), ffmip.FilterPath(int(b.path[0])))
    assert abs(float(a.colors[0, 0]) - float(b.colors[0, 0])) < 1e-4


def test_empty_batch_and_leading_dimensions():
    mip = ffmip.MipMap(random_texture(8, 8, 2))
    for mode in ALL_MODES:
        r = ffmip.filter(mip, np.zeros((0, 4, 2)), mode=mode)
        assert r.colors.shape == (0, 2) and r.path.shape == (0,)
        q = np.random.default_rng(0).uniform(0, 1, (3, 5, 4, 2))
        r = ffmip.filter(mip, q, mode=mode)
        assert r.colors.shape == (3, 5, 2) and r.level.shape == (3, 5) and r.texels.shape == (3, 5)
        flat = ffmip.filter(mip, q.reshape(-1, 4, 2), mode=mode)
        assert np.array_equal(flat.colors, r.colors.reshape(-1, 2))


def test_float32_quads_equal_the_same_values_in_float64():
    mip = ffmip.MipMap(random_texture(32, 32, 3))
    q = np.random.default_rng(1).uniform(0, 1, (500, 4, 2)).astype(np.float32)
    for mode in ALL_MODES:
        a = ffmip.filter(mip, q, mode=mode)
        b = ffmip.filter(mip, q.astype(np.float64), mode=mode)
        assert np.array_equal(a.colors, b.colors) and np.array_equal(a.path, b.path)


# ---- The tie rule: a corner on a grid line snaps right / top ---------------------------


def _tie_texture(n=16):
    j, i = np.mgrid[0:n, 0:n]
    return (n * j + i).astype(np.float32)  # every texel distinct


GRID_QUADS = [
    # level-0 texel coordinates of a 16 x 16 texture; corners on grid lines
    [[1, 1], [3, 1], [3, 3], [1, 3]],
    [[2, 5], [4, 5], [4, 6.5], [2, 6.5]],
    [[5.5, 2], [7.25, 2], [7.25, 4], [5.5, 4]],
    [[4, 4], [8, 4], [8, 12], [4, 12]],  # level 1 grid lines
    [[8, 0], [9.5, 0], [9.5, 2], [8, 2]],  # on the texture's bottom edge
    [[-2, 1], [0, 1], [0, 3], [-2, 3]],  # negative coordinates / across the seam
    [[14, 14], [16, 14], [16, 16], [14, 16]],  # top-right corner of the texture
]


@pytest.mark.parametrize("wrap", ["repeat", "clamp"])
@pytest.mark.parametrize("quad", GRID_QUADS)
@pytest.mark.parametrize("weights", ["float", "byte"])
def test_midpoint_tie_rule_right_and_top(wrap, quad, weights):
    tex = _tie_texture()
    mip = ffmip.MipMap(tex, wrap)
    levels = levels_of(mip)
    q = _uv(quad, 16, 16)
    r = ffmip.filter(mip, q[None], mode="ffm", M=16, snapping="midpoint", weights=weights)
    right_top = R.ffm(levels, q, 16, "midpoint", "byte" if weights == "byte" else "float", wrap, wrap)
    left_bottom = R.ffm(levels, q, 16, "midpoint", "byte" if weights == "byte" else "float", wrap, wrap,
                        tie="left_bottom")
    assert r.level[0] == right_top["level"]
    np.testing.assert_allclose(r.colors[0], right_top["color"], atol=1e-4)
    # the footprint is one where the rule matters
    assert np.abs(right_top["color"] - left_bottom["color"]).max() > 0.05


@pytest.mark.parametrize("weights", ["float", "byte"])
@pytest.mark.parametrize("quad,rows,cols", [
    # level-0 texels of a 16 x 16 texture, all at level 0 in a 4 x 4 window;
    # the nearest grid corners bound the texels rows x cols
    ([[1.7, 1.2], [3.2, 1.4], [3.4, 3.4], [1.6, 3.3]], slice(1, 3), slice(2, 3)),  # outward would give 1..4
    ([[0.5, 0.5], [2.5, 0.5], [2.5, 2.5], [0.5, 2.5]], slice(1, 3), slice(1, 3)),  # half-way: right and top
    ([[5.4, 6.6], [8.4, 6.6], [8.4, 9.4], [5.4, 9.4]], slice(7, 9), slice(5, 8)),
    # 4.2 texels wide: eq 11 asks for level 1, but the nearest corners span 4
    ([[1.6, 1.6], [5.8, 1.6], [5.8, 5.8], [1.6, 5.8]], slice(2, 6), slice(2, 6)),
])
def test_integer_snapping_takes_the_nearest_grid_corner(quad, rows, cols, weights):
    tex = _tie_texture()
    mip = ffmip.MipMap(tex, "clamp")
    r = ffmip.filter(mip, _uv(quad, 16, 16)[None], mode="ffm", M=16, snapping="integer", weights=weights)
    assert r.path[0] == int(P.FFM) and r.level[0] == 0
    # the snapped quad is a box of whole texels, so every weight is 1 (255)
    assert r.colors[0, 0] == pytest.approx(tex[rows, cols].mean(), abs=1e-4)


def test_nearest_centre_on_a_texel_boundary_takes_the_right_top_texel():
    tex = _tie_texture()
    mip = ffmip.MipMap(tex, "clamp")
    # centre (4, 6) in texels: on a vertical and a horizontal grid line
    r = ffmip.filter(mip, _uv([[3, 5], [5, 5], [5, 7], [3, 7]], 16, 16)[None], mode="nearest")
    assert r.colors[0, 0] == tex[6, 4]


def test_collapsed_footprint_with_float_weights_is_the_documented_box():
    """A footprint whose snapped corners lie on one line has no snapped area:
    Path.FFM_COLLAPSED; with collapsed="box", the box over the texels its
    snapped corners span, for byte and float weights alike."""
    tex = _tie_texture()
    mip = ffmip.MipMap(tex, "clamp")
    want = tex[0:8, 0].mean()  # column 0, rows 0..7 (2 x 8 window at level 0)
    quads = [
        [[0.3, 0.5], [0.4, 2.5], [0.6, 7.5], [0.5, 1.5]],
        [[0.3, 0.5], [0.4, 1.5], [0.6, 7.5], [0.5, 6.5]],
        [[0.3, 0.5], [0.4, 3.5], [0.6, 7.5], [0.5, 5.5]],
    ]
    got = []
    for quad in quads:
        for weights in ("byte", "float"):
            r = ffmip.filter(mip, _uv(quad, 16, 16)[None], mode="ffm", M=16, weights=weights, collapsed="box")
            got.append((quad, weights, float(r.colors[0, 0]), ffmip.FilterPath(int(r.path[0])).name))
    bad = [g for g in got if g[2] != pytest.approx(want, abs=1e-4) or g[3] != "FFM_COLLAPSED"]
    assert not bad, f"expected {want} via FFM_COLLAPSED; got {bad}"


@pytest.mark.parametrize("collapsed", ["midline", "box"])
def test_footprint_inside_one_texel_is_that_texel(collapsed):
    """Every corner in one level-0 texel (midpoint snapping): the snapped quad
    is that texel's centre, so FFM gives the texel itself, one texel read, path
    FFM_COLLAPSED, whichever collapsed rule is set. The same quad across a
    texel boundary reads the box over both texels under collapsed="box"."""
    tex = _tie_texture()
    mip = ffmip.MipMap(tex, "clamp")
    inside = [[6.1, 3.2], [6.9, 3.1], [6.8, 3.9], [6.2, 3.7]]
    r = ffmip.filter(mip, _uv(inside, 16, 16)[None], mode="ffm", M=16, collapsed=collapsed)
    assert ffmip.FilterPath(int(r.path[0])).name == "FFM_COLLAPSED"
    assert (r.level[0], r.texels[0], r.colors[0, 0]) == (0.0, 1, tex[3, 6])
    across = [[6.6, 3.2], [7.4, 3.1], [7.3, 3.4], [6.7, 3.3]]
    r = ffmip.filter(mip, _uv(across, 16, 16)[None], mode="ffm", M=16, collapsed=collapsed)
    assert ffmip.FilterPath(int(r.path[0])).name == "FFM_COLLAPSED"
    if collapsed == "box":
        assert r.texels[0] == 2 and r.colors[0, 0] == pytest.approx((tex[3, 6] + tex[3, 7]) / 2)
    else:
        assert tex[3, 6] < r.colors[0, 0] < tex[3, 7]


@pytest.mark.parametrize("mode", ["ffm", "ffm_adaptive"])
@pytest.mark.parametrize("wrap", ["repeat", "black"])
def test_collapsed_footprints_take_the_mean_along_their_midline(mode, wrap):
    """By default (collapsed="midline") a footprint that snapping leaves with no
    area is the width-weighted mean along the unsnapped quad's midline at FFM's
    level: checked against numpy at the level the pixel reports, and against
    the exact box mean there, which it approximates for thin needles (those
    collapse most, at grazing angles)."""
    tex = random_texture(64, 64, 3, seed=11)
    mip = ffmip.MipMap(tex, wrap)
    levels = levels_of(mip)
    rng = np.random.default_rng(4)
    n = 400
    centre = rng.uniform(-0.2, 1.2, (n, 1, 2))
    angle = rng.uniform(0, np.pi, n)
    along = np.stack([np.cos(angle), np.sin(angle)], 1)[:, None, :] * rng.uniform(4, 40, (n, 1, 1)) / 64
    across = np.stack([-np.sin(angle), np.cos(angle)], 1)[:, None, :] * rng.uniform(0.05, 0.6, (n, 1, 1)) / 64
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], np.float64)
    q = centre + corners[None, :, :1] * along / 2 + corners[None, :, 1:] * across / 2
    r = ffmip.filter(mip, q, mode=mode, M=16)
    box = ffmip.filter(mip, q, mode=mode, M=16, collapsed="box")
    hit = np.flatnonzero(r.path == int(P.FFM_COLLAPSED))
    assert len(hit) > 20, "the set must exercise the collapsed case"
    assert (box.path[hit] == int(P.FFM_COLLAPSED)).all()
    err_midline, err_box = [], []
    for k in hit:
        level = int(r.level[k])
        assert r.level[k] == box.level[k]
        lv = levels[level]
        qt = R.period_shift(q[k], wrap, wrap) * [lv.shape[1], lv.shape[0]]
        np.testing.assert_allclose(r.colors[k], R.midline_mean(lv, qt, wrap, wrap), atol=2e-5)
        exact = R.box_mean(lv, q[k], wrap, wrap)
        err_midline.append(np.abs(r.colors[k] - exact).max())
        err_box.append(np.abs(box.colors[k] - exact).max())
    # far closer to the exact mean at that level than the box
    assert np.mean(err_midline) < 0.5 * np.mean(err_box)
    # The other pixels do not depend on the option (two-window pixels do where
    # a half collapses).
    other = ~np.isin(r.path, [int(P.FFM_COLLAPSED), int(P.FFM_TWO_WINDOWS)])
    np.testing.assert_array_equal(r.colors[other], box.colors[other])


@pytest.mark.parametrize("start", range(4))
@pytest.mark.parametrize("reverse", [False, True])
def test_collapsed_needle_weighs_its_wide_end_as_its_area_does(start, reverse):
    """A horizontal trapezoid needle inside one texel row (so snapping
    collapses it) over texels 0 on the left half, 1 on the right: the width
    weighting gives its exact box mean, 0.1 texels wide at u = 0.25 growing
    linearly to 0.3 at 7.75 (a mean along its edges would give the length
    share, 3.75 / 7.5). The same for every labelling of its corners."""
    tex = np.zeros((16, 16, 1), np.float32)
    tex[:, 4:8] = 1
    mip = ffmip.MipMap(tex, "clamp")
    y = 5.5
    quad = [[0.25, y - 0.05], [7.75, y - 0.15], [7.75, y + 0.15], [0.25, y + 0.05]]
    quad = quad[start:] + quad[:start]
    if reverse:
        quad = quad[::-1]
    r = ffmip.filter(mip, _uv(quad, 16, 16)[None], mode="ffm", M=16)
    assert ffmip.FilterPath(int(r.path[0])) == P.FFM_COLLAPSED and r.level[0] == 0

    def area(x0, x1):  # of the trapezoid between x0 and x1
        width = lambda x: 0.1 + 0.2 * (x - 0.25) / 7.5  # noqa: E731
        return (x1 - x0) * (width(x0) + width(x1)) / 2

    want = area(4, 7.75) / area(0.25, 7.75)
    assert r.colors[0, 0] == pytest.approx(want, abs=1e-6)
    exact = ffmip.filter(mip, _uv(quad, 16, 16)[None], mode="reference").colors[0, 0]
    assert exact == pytest.approx(want, abs=1e-6)


@pytest.mark.parametrize("M", [8, 64])
@pytest.mark.parametrize("snapping", ["midpoint", "integer"])
def test_smallest_and_largest_M_use_the_right_windows(M, snapping):
    tex = random_texture(128, 128, 1, seed=M)
    mip = ffmip.MipMap(tex)
    q = np.random.default_rng(M).uniform(0, 1, (2000, 1, 2)) + np.random.default_rng(M + 1).normal(0, 0.03, (2000, 4, 2))
    r = ffmip.filter(mip, q, mode="ffm", M=M, snapping=snapping)
    table_paths = np.isin(r.path, [int(P.FFM), int(P.FFM_COLLAPSED)])
    assert table_paths.mean() > 0.9
    assert (r.texels[r.path == int(P.FFM)] == M).all()
    # collapsed: the mean along the midline reads one texel per piece of it;
    # the corners, so the midline too, lie within the a x b window's texels,
    # so it has at most a + b - 1 pieces, and a + b <= M/2 + 2
    collapsed = r.texels[r.path == int(P.FFM_COLLAPSED)]
    assert ((collapsed >= 1) & (collapsed <= M // 2 + 1)).all()
    lf = r.path == int(P.LEVEL_FALLBACK)
    assert (r.path[~table_paths & ~lf] == 255).sum() == 0


# ---- Property: any finite footprint gives a finite, in-range colour ----------------------

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import example, given, settings, strategies as st  # noqa: E402

coord = st.one_of(
    st.floats(-3, 3, allow_nan=False),
    st.floats(-200, 200, allow_nan=False),
    st.integers(-64, 64).map(lambda k: k / 16),
    st.sampled_from([0.0, 1.0, -1.0, 0.5, 1e-300, -1e-300, 5e-324]),
)
corner = st.tuples(coord, coord)


@pytest.mark.parametrize("mode", ALL_MODES)
@settings(max_examples=60)
@given(corners=st.lists(corner, min_size=4, max_size=4),
       jitter=st.sampled_from([0.0, 1e-9, 1e-15]),
       key=st.sampled_from([(1, 1, "repeat"), (3, 5, "clamp"), (16, 16, "black"), (37, 29, "repeat")]))
@example(corners=[(1.5, 0.0)] * 4, jitter=1e-9, key=(1, 1, "repeat"))  # found by hypothesis
@example(corners=[(0.0, 0.0)] * 4, jitter=1e-15, key=(1, 1, "repeat"))  # found by hypothesis: a midline 1e-15 wide
@example(corners=[(0.0, -91.0), (0.0, 0.5), (0.0, -91.0), (-12.0, 0.0)], jitter=1e-9,
         key=(3, 5, "clamp"))  # found by hypothesis: a sliver whose exact integral was rounding
def test_any_finite_footprint_gives_a_finite_in_range_colour(mode, corners, jitter, key):
    h, w, wrap = key
    tex = random_texture(h, w, 2, seed=h + w)
    mip = ffmip.MipMap(tex, wrap)
    q = np.array(corners, np.float64)[None]
    q = q + jitter * np.arange(8).reshape(1, 4, 2)
    lo = min(float(tex.min()), 0.0) if wrap == "black" else float(tex.min())
    ffm_options = [dict(M=8), dict(M=64, snapping="integer", weights="float"), dict(M=16, midline_width=2.0)]
    for kw in (ffm_options if mode.startswith("ffm") else [{}]):
        r = ffmip.filter(mip, q, mode=mode, **kw)
        assert int(r.path[0]) != int(P.INVALID)
        assert np.isfinite(r.colors).all() and np.isfinite(r.level).all(), (r.colors, r.level)
        assert (r.colors >= lo - 1e-5).all() and (r.colors <= tex.max() + 1e-5).all(), r.colors


def test_needle_outgrowing_the_bracketing_shapes_still_uses_a_window():
    """Found in review: a needle whose snapped extent fits neither shape around
    eq 8's a at any level, but the 4x4 window at the top level. FFM falls back
    to the other shapes there before giving up to trilinear."""
    mip = ffmip.MipMap(random_texture(3, 5, 1, seed=11), "repeat")
    q = (np.array([(0, 0), (13, -3.25), (13, -3.25), (0, 0)], np.float64) / [5, 3])[None]
    r = ffmip.filter(mip, q, mode="ffm", M=16)
    assert int(r.path[0]) in (int(ffmip.FilterPath.FFM), int(ffmip.FilterPath.FFM_COLLAPSED)), ffmip.FilterPath(int(r.path[0]))
    assert int(r.level[0]) == mip.levels - 1


@pytest.mark.parametrize("size", [1e-4, 1e-5, 1e-6])
def test_reference_of_a_tiny_quad_far_from_the_origin(size):
    """A square `size` texels wide straddling the boundary between texels 1499
    and 1500 of a 2048 x 2048 ramp (t = column index), 1700 rows up: exactly
    half in each, so 1499.5. Areas taken in absolute coordinates (shoelace terms
    ~2.5e6) would lose the square's area to cancellation."""
    tex = np.broadcast_to(np.arange(2048, dtype=np.float32)[None, :, None], (2048, 2048, 1)).copy()
    mip = ffmip.MipMap(tex, "clamp")
    x0, x1, y0, y1 = 1500 - size / 2, 1500 + size / 2, 1700.2, 1700.2 + size
    q = (np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) / 2048)[None]
    r = ffmip.filter(mip, q, mode="reference")
    assert abs(float(r.colors[0, 0]) - 1499.5) < 1e-4, float(r.colors[0, 0])
