"""Small, slow, independent numpy/Python re-implementations of what the native
core computes, written from the documented rules (addon/api.py and the
headers under addon/native/), for the unit tests to compare against.

Nothing here imports the core's code paths: polygons are clipped per texel
(Sutherland-Hodgman) instead of the core's signed-area accumulation, MIP
levels are reduced by an explicit overlap matrix, and FFM is re-derived from
the level/snap/split/normalise rules.

Conventions (as the API): UV (u right, v up); level-l texel coordinates are
x = u * width_l, y = v * height_l; texel (i, j) is the square [i, i+1] x [j, j+1];
arrays are [row j, column i, channel].
"""

from __future__ import annotations

import math
from math import comb, floor

import numpy as np

# ---- Wrap and texel fetch ---------------------------------------------------------


def wrap_index(i: int, n: int, wrap: str):
    """Index after the wrap rule, or None (black, outside)."""
    if 0 <= i < n:
        return i
    if wrap == "repeat":
        return i % n
    if wrap == "clamp":
        return 0 if i < 0 else n - 1
    return None


def texel(level: np.ndarray, i: int, j: int, wrap_u: str, wrap_v: str) -> np.ndarray:
    h, w = level.shape[:2]
    ii, jj = wrap_index(i, w, wrap_u), wrap_index(j, h, wrap_v)
    if ii is None or jj is None:
        return np.zeros(level.shape[2])
    return level[jj, ii].astype(np.float64)


# ---- Polygon clipping ---------------------------------------------------------------


def _clip(poly, axis: int, value: float, keep_greater: bool):
    out = []
    n = len(poly)
    for k in range(n):
        cur, prev = poly[k], poly[k - 1]
        cin = cur[axis] >= value if keep_greater else cur[axis] <= value
        pin = prev[axis] >= value if keep_greater else prev[axis] <= value
        if cin != pin:
            t = (value - prev[axis]) / (cur[axis] - prev[axis])
            x = [prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])]
            x[axis] = value
            out.append((x[0], x[1]))
        if cin:
            out.append((cur[0], cur[1]))
    return out


def polygon_area(poly) -> float:
    n = len(poly)
    if n < 3:
        return 0.0
    s = 0.0
    for k in range(n):
        x0, y0 = poly[k]
        x1, y1 = poly[(k + 1) % n]
        s += x0 * y1 - x1 * y0
    return abs(0.5 * s)


def coverage(poly, x0: int, y0: int, w: int, h: int) -> np.ndarray:
    """(h, w) areas of poly inside each unit cell (x0 + c, y0 + r), by clipping."""
    out = np.zeros((h, w))
    poly = [(float(x), float(y)) for x, y in poly]
    for r in range(h):
        y = y0 + r
        strip = _clip(_clip(poly, 1, y, True), 1, y + 1, False)
        if len(strip) < 3:
            continue
        for c in range(w):
            x = x0 + c
            cell = _clip(_clip(strip, 0, x, True), 0, x + 1, False)
            out[r, c] = polygon_area(cell)
    return out


def _segments_cross(a, b, c, d):
    r = (b[0] - a[0], b[1] - a[1])
    s = (d[0] - c[0], d[1] - c[1])
    den = r[0] * s[1] - r[1] * s[0]
    if den == 0:
        return None
    ca = (c[0] - a[0], c[1] - a[1])
    t = (ca[0] * s[1] - ca[1] * s[0]) / den
    u = (ca[0] * r[1] - ca[1] * r[0]) / den
    if not (0 < t < 1 and 0 < u < 1):
        return None
    return (a[0] + r[0] * t, a[1] + r[1] * t)


def quad_lobes(q):
    """The region a quad stands for (coverage.h's documented rule): the quad
    when simple, else its two lobes split where the edges cross."""
    p = [tuple(map(float, c)) for c in q]
    x = _segments_cross(p[1], p[2], p[3], p[0])
    if x is not None:
        return [[p[0], p[1], x], [x, p[2], p[3]]]
    x = _segments_cross(p[0], p[1], p[2], p[3])
    if x is not None:
        return [[p[1], p[2], x], [x, p[3], p[0]]]
    return [p]


# ---- Exact box mean (what mode "reference" should return) ----------------------------


def box_mean(level: np.ndarray, quad_uv, wrap_u="repeat", wrap_v="repeat") -> np.ndarray:
    """Area-weighted mean of the level's texels (constant squares) over the quad,
    by per-texel polygon clipping. Zero values outside the texture under black,
    with the outside area still in the denominator."""
    h, w = level.shape[:2]
    q = np.asarray(quad_uv, np.float64) * [w, h]
    acc = np.zeros(level.shape[2])
    total = 0.0
    for lobe in quad_lobes(q):
        xs = [c[0] for c in lobe]
        ys = [c[1] for c in lobe]
        x0, y0 = floor(min(xs)), floor(min(ys))
        cw, ch = max(1, math.ceil(max(xs)) - x0), max(1, math.ceil(max(ys)) - y0)
        cov = coverage(lobe, x0, y0, cw, ch)
        total += polygon_area(lobe)
        for r, c in zip(*np.nonzero(cov)):
            acc += cov[r, c] * texel(level, x0 + c, y0 + r, wrap_u, wrap_v)
    return acc / total


# ---- Footprint geometry (footprint.h) ------------------------------------------------


def cross(a, b) -> float:
    return a[0] * b[1] - a[1] * b[0]


def footprint_center(q) -> np.ndarray:
    """Where the diagonals cross, if they cross inside both; else the corner mean
    (also where they are parallel to within rounding, |sin| <= 1e-12)."""
    p = np.asarray(q, np.float64)
    d1, d2 = p[2] - p[0], p[3] - p[1]
    den = cross(d1, d2)
    c = corner_mean(p)
    if den * den > 1e-24 * (np.dot(d1, d1) * np.dot(d2, d2)):
        t = cross(p[1] - p[0], d2) / den
        s = cross(p[1] - p[0], d1) / den
        if 0 < t < 1 and 0 < s < 1:
            c = p[0] + d1 * t
    return c


def derivatives(q):
    p = np.asarray(q, np.float64)
    r1 = ((p[1] - p[0]) + (p[2] - p[3])) * 0.5
    r2 = ((p[3] - p[0]) + (p[2] - p[1])) * 0.5
    return r1, r2


# ---- Bilinear, trilinear, nearest, supersample ---------------------------------------


def bilinear(level: np.ndarray, uv, wrap_u="repeat", wrap_v="repeat") -> np.ndarray:
    h, w = level.shape[:2]
    x, y = uv[0] * w - 0.5, uv[1] * h - 0.5
    i, j = floor(x), floor(y)
    tx, ty = x - i, y - j
    t = lambda a, b: texel(level, a, b, wrap_u, wrap_v)  # noqa: E731
    bottom = t(i, j) * (1 - tx) + t(i + 1, j) * tx
    top = t(i, j + 1) * (1 - tx) + t(i + 1, j + 1) * tx
    return bottom * (1 - ty) + top * ty


def trilinear_lambda(levels, q) -> float:
    h0, w0 = levels[0].shape[:2]
    r1, r2 = derivatives(q)
    qq = max(math.hypot(r1[0] * w0, r1[1] * h0), math.hypot(r2[0] * w0, r2[1] * h0))
    if not qq > 1:
        return 0.0
    return min(math.log2(qq), len(levels) - 1)


def trilinear(levels, q, wrap_u="repeat", wrap_v="repeat"):
    """(colour, lambda) of paper eqs 4-5 at the footprint's centre."""
    lam = trilinear_lambda(levels, q)
    c = footprint_center(q)
    l = floor(lam)
    f = lam - l
    fine = bilinear(levels[l], c, wrap_u, wrap_v)
    if f == 0 or l + 1 >= len(levels):
        return fine, lam
    return fine * (1 - f) + bilinear(levels[l + 1], c, wrap_u, wrap_v) * f, lam


def nearest(level, q, wrap_u="repeat", wrap_v="repeat"):
    h, w = level.shape[:2]
    c = footprint_center(q)
    return texel(level, floor(c[0] * w), floor(c[1] * h), wrap_u, wrap_v)


def supersample(level, q, n: int, wrap_u="repeat", wrap_v="repeat"):
    p = np.asarray(q, np.float64)
    acc = 0.0
    for b in range(n):
        for a in range(n):
            s, t = (a + 0.5) / n, (b + 0.5) / n
            lo = p[0] + (p[1] - p[0]) * s
            hi = p[3] + (p[2] - p[3]) * s
            acc = acc + bilinear(level, lo + (hi - lo) * t, wrap_u, wrap_v)
    return acc / (n * n)


# ---- MIP levels (mipmap.h's odd-size rule) --------------------------------------------


def reduction_matrix(n: int) -> np.ndarray:
    """(m, n), m = ceil(n / 2): output texel k covers [k n/m, (k+1) n/m] of the
    source axis; weights are the exact overlaps, normalised."""
    m = max(1, (n + 1) // 2)
    scale = n / m
    W = np.zeros((m, n))
    for k in range(m):
        lo, hi = k * scale, (k + 1) * scale
        for s in range(n):
            W[k, s] = max(0.0, min(s + 1, hi) - max(s, lo)) / scale
    return W


def mip_levels(tex: np.ndarray) -> list[np.ndarray]:
    levels = [np.asarray(tex, np.float64)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        cur = levels[-1]
        Wu = reduction_matrix(cur.shape[1])
        Wv = reduction_matrix(cur.shape[0])
        levels.append(np.einsum("ki,jic->jkc", Wu, np.einsum("lj,jic->lic", Wv, cur)))
    return levels


# ---- Tables (tables.h) ---------------------------------------------------------------


def window_shapes(M: int):
    return [(a, M // a) for a in (2, 4, 8, 16, 32) if a <= M // 2 and M // a >= 2]


def grid_size(snapping: str, a: int, b: int):
    return (a, b) if snapping == "midpoint" else (a + 1, b + 1)


def position(snapping: str, a: int, b: int, p: int):
    gw, _ = grid_size(snapping, a, b)
    off = 0.5 if snapping == "midpoint" else 0.0
    return (p % gw + off, p // gw + off)


def triple_index(i: int, j: int, k: int) -> int:
    return comb(k, 3) + comb(j, 2) + i


def triangle_weights(snapping: str, a: int, b: int, i: int, j: int, k: int) -> np.ndarray:
    """M coverage fractions (texel x + y a) of the triangle on positions i, j, k."""
    tri = [position(snapping, a, b, p) for p in (i, j, k)]
    # positions are exact halves: collinear corners cover exactly nothing
    if (tri[1][0] - tri[0][0]) * (tri[2][1] - tri[0][1]) == (tri[2][0] - tri[0][0]) * (tri[1][1] - tri[0][1]):
        return np.zeros(a * b)
    return coverage(tri, 0, 0, a, b).reshape(-1)


def byte_weight(w):
    """round(255 w), halves up (as the paper's bytes)."""
    return np.floor(255.0 * np.asarray(w, np.float64) + 0.5).astype(np.int64)


# ---- FFM, re-derived from the documented rules (ffm_plan.cpp, ffm_window.cpp) ----------


def ceil_log2(x: float) -> int:
    m, e = math.frexp(x)
    return e - 1 if m == 0.5 else e


def corner_mean(q) -> np.ndarray:
    """Mean of the corners summed in sorted order per axis, ((a + b) + (c + d)) / 4,
    so that it does not depend on the corners' labels (vec2.h)."""
    p = np.asarray(q, np.float64)
    out = []
    for axis in (0, 1):
        a, b, c, d = sorted(float(v) for v in p[:, axis])
        out.append(((a + b) + (c + d)) * 0.25)
    return np.array(out)


def period_shift(q, wrap_u: str, wrap_v: str) -> np.ndarray:
    """The quad shifted by whole periods on repeat axes as footprint.h does it:
    by the floor of its lowest corner, so corners on grid lines round alike."""
    p = np.asarray(q, np.float64).copy()
    if wrap_u == "repeat":
        p[:, 0] -= floor(p[:, 0].min())
    if wrap_v == "repeat":
        p[:, 1] -= floor(p[:, 1].min())
    return p


def snap(qt, snapping: str, a: int, b: int, tie: str = "right_top"):
    """Snapped grid indices (gx, gy) of the corners of qt (level texel coords), the
    window's lower-left (x0, y0) and whether they fit an a x b window.
    tie: the midpoint rule for a corner on a grid line, "right_top" (documented)
    or "left_bottom" (the alternative, to show a test can tell them apart)."""
    if snapping == "midpoint":
        if tie == "right_top":
            gx = [floor(x) for x, _ in qt]
            gy = [floor(y) for _, y in qt]
        else:
            gx = [math.ceil(x) - 1 for x, _ in qt]
            gy = [math.ceil(y) - 1 for _, y in qt]
        extra = 1
    else:
        gx = [floor(x + 0.5) for x, _ in qt]
        gy = [floor(y + 0.5) for _, y in qt]
        extra = 0
    x0, x1, y0, y1 = min(gx), max(gx), min(gy), max(gy)
    fits = x1 - x0 + extra <= a and y1 - y0 + extra <= b
    span = (max(0, x1 - x0 + extra - 1), max(0, y1 - y0 + extra - 1))
    return gx, gy, x0, y0, fits, span


def plan(levels, q0, M: int, snapping: str, fit: bool, tie: str = "right_top", search: str = "candidates"):
    """FFM's level and shape for the quad q0 (level-0 texel coordinates), per
    ffm_plan.cpp's documented eq 9 rounding: the candidates are the two table shapes
    around eq 8's a = sqrt(M f), f = u / v ("all": every shape, the rule before
    the speed-ups); each starts at eq 11's level (one below with integer
    snapping); with fit, the finest level at
    which a candidate's window holds the snapped corners, ties to the aspect
    nearest the bounding box's, then the first candidate; if none fits at the
    top level, any shape that does there. None if none fits."""
    h0, w0 = levels[0].shape[:2]
    top = len(levels) - 1
    du = max(q0[:, 0].max() - q0[:, 0].min(), 1e-9)
    dv = max(q0[:, 1].max() - q0[:, 1].min(), 1e-9)
    shapes = window_shapes(M)
    if search == "candidates":
        e = math.frexp(M * du / dv)[1] - 1  # floor(log2(M f))
        i0 = min(max(e // 2 - 1, 0), len(shapes) - 1)
        shapes = shapes[i0:i0 + 2]
    cands = []
    for a, b in shapes:
        need = max(du / a, dv / b)
        l = min(ceil_log2(need), top) if need > 1 else 0
        r = (a * dv) / (b * du)
        cands.append((l, max(r, 1 / r), a, b))
    if not fit:
        best = min(cands, key=lambda c: (c[0], c[1]))
        return best[0], best[2], best[3]
    # I rounds to the nearest grid corner, which can shrink an extent by up to
    # a texel: its window may hold the snapped corners one level below eq 11's
    first = [max(0, c[0] - (snapping == "integer")) for c in cands]
    for l in range(min(first), top + 1):
        hl, wl = levels[l].shape[:2]
        qt = q0 * [wl / w0, hl / h0]
        ok = [c for c, f in zip(cands, first) if f <= l and snap(qt, snapping, c[2], c[3], tie)[4]]
        if ok:
            best = min(ok, key=lambda c: c[1])
            return l, best[2], best[3]
    # No candidate fits even at the top level: the first shape (a ascending)
    # that holds the snapped corners there.
    hl, wl = levels[top].shape[:2]
    qt = q0 * [wl / w0, hl / h0]
    for a, b in window_shapes(M):
        if snap(qt, snapping, a, b, tie)[4]:
            return top, a, b
    return None


def split(gx, gy, pos):
    """Two triangles (corner indices) of the snapped quad: the interior diagonal
    of a simple non-convex quad, else the shorter one, ties to the one holding
    the smallest position."""

    def area2(i, j, k):
        return (gx[j] - gx[i]) * (gy[k] - gy[i]) - (gx[k] - gx[i]) * (gy[j] - gy[i])

    def same_side(s, t):
        return (s > 0 and t > 0) or (s < 0 and t < 0)

    ok02 = same_side(area2(0, 1, 2), area2(0, 2, 3))
    ok13 = same_side(area2(1, 2, 3), area2(1, 3, 0))
    if ok02 != ok13:
        use02 = ok02
    else:
        l02 = (gx[2] - gx[0]) ** 2 + (gy[2] - gy[0]) ** 2
        l13 = (gx[3] - gx[1]) ** 2 + (gy[3] - gy[1]) ** 2
        use02 = l02 < l13 if l02 != l13 else min(pos[0], pos[2]) <= min(pos[1], pos[3])
    d = 0 if use02 else 1
    return [(d, d + 1, (d + 2) % 4), (d, (d + 2) % 4, (d + 3) % 4)]


def ffm(levels, quad_uv, M=16, snapping="midpoint", weights="float", wrap_u="repeat", wrap_v="repeat",
        tie="right_top", collapsed="midline", midline_width=0.0):
    """FFM for one footprint: dict(color, level, path, texels, tris) where path is
    "FFM", "FFM_COLLAPSED" or "LEVEL_FALLBACK" and tris the two triangles'
    snap-position triples. A collapsed footprint (no snapped area) is the
    width-weighted mean along the unsnapped quad's midline at the level
    ("midline"; texels None) or the box over the snapped corners' span ("box").
    A footprint narrower than midline_width texels at the level
    (width_across_midline) takes its midline mean, path "FFM_MIDLINE"."""
    q = period_shift(quad_uv, wrap_u, wrap_v)
    h0, w0 = levels[0].shape[:2]
    q0 = q * [w0, h0]
    pl = plan(levels, q0, M, snapping, True, tie)
    if pl is None:
        col, lam = trilinear(levels, q, wrap_u, wrap_v)
        return dict(color=col, level=lam, path="LEVEL_FALLBACK", texels=None, tris=None)
    l, a, b = pl
    hl, wl = levels[l].shape[:2]
    qt = q0 * [wl / w0, hl / h0]
    if midline_width > 0 and width_across_midline(qt) < midline_width:
        return dict(color=midline_mean(levels[l], qt, wrap_u, wrap_v), level=l, path="FFM_MIDLINE", texels=None,
                    tris=None)
    gx, gy, x0, y0, _, span = snap(qt, snapping, a, b, tie)
    gw = grid_size(snapping, a, b)[0]
    pos = [(gx[k] - x0) + (gy[k] - y0) * gw for k in range(4)]
    tris = []
    wsum = np.zeros(M)
    for tri in split(gx, gy, pos):
        i, j, k = sorted(pos[c] for c in tri)
        tris.append((i, j, k))
        if i == j or j == k:
            continue
        w = triangle_weights(snapping, a, b, i, j, k)
        wsum += byte_weight(w) if weights == "byte" else w
    fetch = lambda t: texel(levels[l], x0 + t % a, y0 + t // a, wrap_u, wrap_v)  # noqa: E731
    if not (wsum > 0).any():
        if collapsed == "midline":
            return dict(color=midline_mean(levels[l], qt, wrap_u, wrap_v), level=l, path="FFM_COLLAPSED", texels=None,
                        tris=tris)
        vals = [fetch(x + y * a) for y in range(span[1] + 1) for x in range(span[0] + 1)]
        return dict(color=np.mean(vals, axis=0), level=l, path="FFM_COLLAPSED", texels=len(vals), tris=tris)
    col = sum(wsum[t] * fetch(t) for t in range(M) if wsum[t] > 0) / wsum.sum()
    return dict(color=col, level=l, path="FFM", texels=M, tris=tris, pos=pos, shape=(a, b))


def ffm_exact(levels, quad_uv, M=16, window="eq11", wrap_u="repeat", wrap_v="repeat"):
    """ffm_exact for a footprint with area: FFM's level (eq 11's for "eq11", the
    fitted one for "fit"), exact coverage of the unsnapped quad over the cells
    it touches. Returns (colour, level) or None where the core documents a
    fallback (no level fits, > 4096 cells)."""
    q = period_shift(quad_uv, wrap_u, wrap_v)
    h0, w0 = levels[0].shape[:2]
    q0 = q * [w0, h0]
    pl = plan(levels, q0, M, "midpoint", window == "fit")
    if pl is None:
        return None
    l = pl[0]
    hl, wl = levels[l].shape[:2]
    qt = q0 * [wl / w0, hl / h0]
    acc = np.zeros(levels[0].shape[2])
    total = 0.0
    x0, y0 = floor(qt[:, 0].min()), floor(qt[:, 1].min())
    cw = max(1, math.ceil(qt[:, 0].max()) - x0)
    ch = max(1, math.ceil(qt[:, 1].max()) - y0)
    if cw * ch > 4096:
        return None
    cov = np.zeros((ch, cw))
    for lobe in quad_lobes(qt):
        cov += coverage(lobe, x0, y0, cw, ch)
    cov = np.minimum(cov, 1.0)
    for r, c in zip(*np.nonzero(cov)):
        acc += cov[r, c] * texel(levels[l], x0 + c, y0 + r, wrap_u, wrap_v)
        total += cov[r, c]
    if not total > 0:
        raise ValueError("ffm_exact reference needs a footprint with area")
    return acc / total, l


# ---- Footprint assembly (footprint_assembly.cpp's documented rule) ---------------------


def trilinear_at(levels, lam: float, uv, wrap_u="repeat", wrap_v="repeat"):
    l = floor(lam)
    f = float(np.float32(lam - l))
    fine = bilinear(levels[l], uv, wrap_u, wrap_v)
    if f == 0 or l + 1 >= len(levels):
        return fine
    return fine * (1 - f) + bilinear(levels[l + 1], uv, wrap_u, wrap_v) * f


def footprint_assembly(levels, q, max_probes=16, wrap_u="repeat", wrap_v="repeat"):
    """(colour, lambda, probes): N trilinear probes stepped along the longer
    derivative vector (paper eqs 6-7), N the side ratio rounded to a power of
    two in log2, capped; probe size max(width, length / N)."""
    h0, w0 = levels[0].shape[:2]
    r1, r2 = derivatives(q)
    a, b = r1 * [w0, h0], r2 * [w0, h0]
    la, lb = a @ a, b @ b
    if la == lb and abs(a[0]) == abs(b[0]) and abs(a[1]) == abs(b[1]):
        # mirror images: a rhombus, whose long axis is its longer diagonal
        use_sum = (a + b) @ (a + b) >= (a - b) @ (a - b)
        axis = r1 + r2 if use_sum else r1 - r2
        long_len = math.sqrt((a + b) @ (a + b)) if use_sum else math.sqrt((a - b) @ (a - b))
    else:
        if la != lb:
            use_a = la > lb
        elif abs(a[0]) != abs(b[0]):
            use_a = abs(a[0]) > abs(b[0])
        else:
            use_a = abs(a[1]) > abs(b[1])
        axis = r1 if use_a else r2
        long_len = math.sqrt(la if use_a else lb)
    width = abs(cross(a, b)) / long_len if long_len > 0 else 0.0
    probes = 1
    if width > 0 and long_len > width:
        probes = int(min(2.0 ** round(math.log2(long_len / width)), max_probes))
    elif width == 0 and long_len > 1:
        probes = max_probes
    probe = max(width, long_len / probes)
    lam = min(math.log2(probe), len(levels) - 1) if probe > 1 else 0.0
    c = footprint_center(q)
    cols = [trilinear_at(levels, lam, c + axis * ((k + 0.5) / probes - 0.5), wrap_u, wrap_v) for k in range(probes)]
    return np.mean(cols, axis=0), lam, probes


# ---- EWA (ewa.cpp's documented rule, after pbrt-v4) -------------------------------------

_EWA_LUT = [float(np.float32(math.exp(-2.0 * k / 128) - math.exp(-2.0))) for k in range(128)]


def _ewa_level(level, uv, d0, d1, max_anisotropy, wrap_u, wrap_v):
    """Weighted mean over the ellipse, shrunk in the level's texels until the
    shorter vector is at most 4 texels and the longer at most 4 max_anisotropy."""
    h, w = level.shape[:2]
    cx, cy = uv[0] * w - 0.5, uv[1] * h - 0.5
    a = np.array([d0[0] * w, d0[1] * h])
    b = np.array([d1[0] * w, d1[1] * h])
    la, lb = math.hypot(*a), math.hypot(*b)
    k = min(1.0, 4.0 / min(la, lb) if min(la, lb) > 0 else math.inf,
            4.0 * max_anisotropy / max(la, lb) if max(la, lb) > 0 else math.inf)
    a, b = a * k, b * k
    M = np.outer(a, a) + np.outer(b, b) + np.eye(2)
    Q = np.linalg.inv(M)
    u_half, v_half = math.sqrt(M[0, 0]), math.sqrt(M[1, 1])
    acc, wsum = 0.0, 0.0
    for it in range(math.ceil(cy - v_half), floor(cy + v_half) + 1):
        tt = it - cy
        for is_ in range(math.ceil(cx - u_half), floor(cx + u_half) + 1):
            ss = is_ - cx
            r2 = Q[0, 0] * ss * ss + 2 * Q[0, 1] * ss * tt + Q[1, 1] * tt * tt
            if r2 >= 1:
                continue
            wgt = _EWA_LUT[min(int(r2 * 128), 127)]
            acc = acc + wgt * texel(level, is_, it, wrap_u, wrap_v)
            wsum += wgt
    return acc / wsum


def ewa(levels, q, max_anisotropy=16.0, wrap_u="repeat", wrap_v="repeat"):
    """(colour, lambda): Gaussian EWA over the ellipse of the derivative
    vectors, anisotropy capped by widening the minor axis, in the two levels
    around log2 of the minor axis (level-0 texels), the centre less whole
    periods on repeat axes."""
    h0, w0 = levels[0].shape[:2]
    major, minor = derivatives(q)
    len0 = lambda d: math.hypot(d[0] * w0, d[1] * h0)  # noqa: E731
    if len0(major) < len0(minor):
        major, minor = minor, major
    major_len, minor_len = len0(major), len0(minor)
    if minor_len > 0 and minor_len * max_anisotropy < major_len:
        grow = major_len / (minor_len * max_anisotropy)
        minor = minor * grow
        minor_len *= grow
    if not minor_len > 0 and major_len > 0:
        minor = np.array([-major[1], major[0]]) * (1.0 / max_anisotropy)
        minor_len = len0(minor)
    c = footprint_center(q)
    if not minor_len > 0:
        return bilinear(levels[0], c, wrap_u, wrap_v), 0.0
    c = c - [floor(c[0]) if wrap_u == "repeat" else 0, floor(c[1]) if wrap_v == "repeat" else 0]
    lam = min(max(math.log2(minor_len), 0.0), len(levels) - 1)
    l = floor(lam)
    f = float(np.float32(lam - l))
    fine = _ewa_level(levels[l], c, major, minor, max_anisotropy, wrap_u, wrap_v)
    if f == 0 or l + 1 >= len(levels):
        return fine, lam
    return fine * (1 - f) + _ewa_level(levels[l + 1], c, major, minor, max_anisotropy, wrap_u, wrap_v) * f, lam


# ---- Zero-area footprints (reference.cpp's edge_mean) -----------------------------------


def _cell_pieces(a, b):
    """Parameters 0 = t0 < ... < tn = 1 where the segment a -> b crosses the
    texel grid lines."""
    d = b - a
    ts = {0.0, 1.0}
    for axis in (0, 1):
        if d[axis] != 0:
            lo, hi = sorted((a[axis], b[axis]))
            for g in range(math.ceil(lo), floor(hi) + 1):
                t = (g - a[axis]) / d[axis]
                if 0 < t < 1:
                    ts.add(t)
    return sorted(ts)


def midline(q_texels):
    """The quad (level texel coordinates) as a thin trapezoid: its midline, the
    bimedian (segment joining the mid-points of opposite edges) that is
    longer, ties to the one whose sorted end points come first; returns its
    ends a, b and the widths across it there, times its length."""
    p = np.asarray(q_texels, np.float64)
    mids = [(p[k] + p[(k + 1) % 4]) / 2 for k in range(4)]
    len2 = [np.sum((mids[k + 2] - mids[k]) ** 2) for k in (0, 1)]
    ends = [sorted([tuple(mids[k]), tuple(mids[k + 2])]) for k in (0, 1)]
    k = (0 if len2[0] > len2[1] else 1) if len2[0] != len2[1] else (0 if ends[0] < ends[1] else 1)
    a, b = mids[k], mids[k + 2]
    d = b - a
    width = lambda e: abs(e[0] * d[1] - e[1] * d[0])  # noqa: E731  (times |d|)
    return a, b, width(p[k + 1] - p[k]), width(p[(k + 3) % 4] - p[k + 2])


def width_across_midline(q_texels):
    """Mean of the widths across the midline at its two ends, in texels."""
    a, b, wa, wb = midline(q_texels)
    length = math.hypot(*(b - a))
    return (wa + wb) / (2 * length) if length > 0 else 0.0


def midline_mean(level, q_texels, wrap_u="repeat", wrap_v="repeat"):
    """FFM's thin footprints (ffm_collapsed.cpp's midline_mean): the integral of the
    texels along the midline, weighted by the quad's width across it, linear
    from one end to the other. A midline of no length gives its texel."""
    a, b, wa, wb = midline(q_texels)
    d = b - a
    if not d.any():
        return texel(level, floor(a[0]), floor(a[1]), wrap_u, wrap_v)
    if wa + wb == 0:
        wa = wb = 1.0
    acc, total = 0.0, 0.0
    ts = _cell_pieces(a, b)
    for t0, t1 in zip(ts, ts[1:]):
        # the integral of the linear width over the piece
        w = (t1 - t0) * (wa + (wb - wa) * 0.5 * (t0 + t1))
        m = a + d * (0.5 * (t0 + t1))
        acc = acc + w * texel(level, floor(m[0]), floor(m[1]), wrap_u, wrap_v)
        total += w
    return acc / total


def edge_mean(level, q_texels, wrap_u="repeat", wrap_v="repeat"):
    """Length-weighted mean of the texels along the quad's four edges (level
    texel coordinates); a quad that is a point gives the texel it lies in."""
    p = np.asarray(q_texels, np.float64)
    acc, total = 0.0, 0.0
    for k in range(4):
        a, b = p[k], p[(k + 1) % 4]
        d = b - a
        ts = _cell_pieces(a, b)
        for t0, t1 in zip(ts, ts[1:]):
            seg = math.hypot(*(d * (t1 - t0)))
            if seg <= 0:
                continue
            m = a + d * (0.5 * (t0 + t1))
            acc = acc + seg * texel(level, floor(m[0]), floor(m[1]), wrap_u, wrap_v)
            total += seg
    if total == 0:
        m = corner_mean(p)
        return texel(level, floor(m[0]), floor(m[1]), wrap_u, wrap_v)
    return acc / total
