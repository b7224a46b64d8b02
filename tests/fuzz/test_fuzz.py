"""The fuzz: random textures, footprints and options through every mode.

Textures 1x1 to 64x64 with 1 to 4 channels, values from tiny (1e-30, float32
subnormals) to huge (ffmip.TEXEL_LIMIT, 1e30), under every wrap per axis;
footprints ordinary, degenerate (points, segments, coincident corners),
needles, huge (10^4 UV; 10^3 for the reference, whose cost follows the
perimeter), far from the origin (10^6 UV), beyond the core's coordinate
limit, and with NaN or infinite corners; every mode with random valid
options. Properties:

- no crash; a corner that is not finite or beyond the limit gives path
  INVALID and colour 0, every other footprint a finite colour;
- every colour lies within [min, max] of the texture's texels per channel (0
  included where an axis wraps black), to a few float32 rounding steps;
- texel counts are >= 0, within the documented bound where a mode has
  one (ewa: 155 ewa_max_anisotropy), and levels lie in [0, levels - 1].

FFMIP_FUZZ_EXAMPLES sets the number of examples (default 200, the normal
run); ``./run fuzz`` runs 20,000.
"""

from __future__ import annotations

import os

import numpy as np
from conftest import require

import ffmip

hypothesis = require("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

EXAMPLES = int(os.environ.get("FFMIP_FUZZ_EXAMPLES", "200"))
WRAPS = ("repeat", "clamp", "black", "mirror")
INVALID = int(ffmip.FilterPath.INVALID)
#: Colours may leave the texels' range by this many float32 steps of its
#: largest magnitude (each weighted mean and blend rounds a few times), plus
#: float32's smallest normal number: below it a product keeps fewer bits, and
#: a mean over a small total weight scales that loss up (ffm_exact gave
#: -1.4e-41 from subnormal texels in [0, 1e-40] over a footprint of 1e-4
#: texels).
RANGE_ULPS = 8
SUBNORMAL_SLACK = float(np.finfo(np.float32).tiny)

# ---- Textures ----------------------------------------------------------------------

MAGNITUDES = (1.0, 1e-30, 1e-40, ffmip.TEXEL_LIMIT, 1e6)


@st.composite
def textures(draw):
    """(texels float32 (h, w, c), wrap_u, wrap_v)."""
    h = draw(st.sampled_from([1, 2, 3, 5, 8, 16, 23, 37, 64]))
    w = draw(st.sampled_from([1, 2, 3, 6, 8, 16, 29, 64]))
    c = draw(st.integers(1, 4))
    kind = draw(st.sampled_from(["uniform", "signed", "constant", "binary", "spikes"]))
    scale = draw(st.sampled_from(MAGNITUDES))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind == "uniform":
        t = rng.random((h, w, c))
    elif kind == "signed":
        t = rng.normal(0, 1, (h, w, c))
    elif kind == "constant":
        t = np.full((h, w, c), rng.normal())
    elif kind == "binary":
        t = (rng.random((h, w, c)) < 0.5).astype(np.float64)
    else:  # mostly zero, a few texels far from it
        t = np.where(rng.random((h, w, c)) < 0.05, rng.normal(0, 1, (h, w, c)), 0.0)
    peak = np.abs(t).max()
    texels = (t * (scale / peak if peak > 1 else scale)).astype(np.float32)  # at most scale in magnitude
    return texels, draw(st.sampled_from(WRAPS)), draw(st.sampled_from(WRAPS))


# ---- Footprints --------------------------------------------------------------------


@st.composite
def footprints(draw, w, h, vast=True):
    """(n, 4, 2) float64 UV quads of mixed kinds for a w x h texture; huge
    ones up to 10^4 UV where ``vast``, 10^3 otherwise."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(1, 24))
    texel = np.array([1.0 / w, 1.0 / h])
    quads = []
    for _ in range(n):
        kind = draw(st.sampled_from(["ordinary", "point", "segment", "coincident", "needle", "huge", "tiny"]))
        centre = rng.uniform(-1.5, 2.5, 2)
        if kind == "ordinary":
            q = centre + rng.normal(0, 1, (4, 2)) * texel * np.exp(rng.uniform(-2, 4))
        elif kind == "point":
            q = np.repeat(centre[None], 4, 0)
        elif kind == "segment":
            d = rng.normal(0, 1, 2) * texel * np.exp(rng.uniform(-2, 5))
            q = centre + np.outer(rng.choice([-1.0, 1.0], 4), d)
        elif kind == "coincident":
            q = centre + rng.normal(0, 1, (4, 2)) * texel * 3
            q[rng.integers(4)] = q[rng.integers(4)]
        elif kind == "needle":
            d = rng.normal(0, 1, 2) * texel * np.exp(rng.uniform(0, 8))
            e = np.array([-d[1], d[0]]) * 10.0 ** rng.uniform(-12, -2)
            q = centre + np.array([-d - e, d - e, d + e, -d + e])
        elif kind == "huge":
            q = centre + rng.normal(0, 1, (4, 2)) * 10.0 ** rng.uniform(1, 4 if vast else 3)
        else:
            q = centre + rng.normal(0, 1, (4, 2)) * texel * 1e-9
        quads.append(q)
    q = np.array(quads)
    far = draw(st.sampled_from([0.0, 0.0, 1e6, -1e6, 1e6 + 0.25, 3e9]))
    if far:
        q[rng.random(n) < 0.5] += far * rng.choice([-1.0, 1.0], 2)
    if draw(st.booleans()):
        bad = rng.integers(n)
        q[bad, rng.integers(4), rng.integers(2)] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    if draw(st.booleans()):
        q = q[:, ::-1] if draw(st.booleans()) else np.roll(q, draw(st.integers(1, 3)), axis=1)
    return np.ascontiguousarray(q)


# ---- Options -----------------------------------------------------------------------

options = st.fixed_dictionaries({
    "mode": st.sampled_from(ffmip.MODES),
    "M": st.sampled_from([8, 16, 32, 64]),
    "snapping": st.sampled_from(["midpoint", "integer"]),
    "weights": st.sampled_from(["byte", "float"]),
    "isotropy_limit": st.floats(1.0, 100.0),
    "two_windows": st.booleans(),
    "two_window_limit": st.floats(1.0, 100.0),
    "preset": st.sampled_from(["none", "best"]),
    "collapsed": st.sampled_from(["midline", "box"]),
    "midline_width": st.floats(0.0, 4.0),
    "exact_window": st.sampled_from(["eq11", "fit"]),
    "ewa_max_anisotropy": st.floats(1.0, 64.0),
    "fa_max_probes": st.integers(1, 64),
    "supersample": st.integers(1, 12),
    "threads": st.integers(0, 2),
})


def texel_bound(opts) -> float:
    """The most texels a pixel reads in a mode with a fixed bound (inf elsewhere)."""
    return {
        "nearest": 1,
        "bilinear": 4,
        "trilinear": 8,  # bilinear in two levels
        "footprint_assembly": 8 * opts["fa_max_probes"],
        "ewa": 155 * opts["ewa_max_anisotropy"],  # ewa.cpp's bound
        "supersample": 4 * opts["supersample"] ** 2,
    }.get(opts["mode"], np.inf)


def _within(q: np.ndarray, mip: ffmip.MipMap, fraction: float) -> np.ndarray:
    """Footprints whose corners are finite and within ``fraction`` of the core's
    limit, 2^28 level-0 texels from the origin (mipmap.h's uv_limit)."""
    h, w = mip.level_shape(0)
    limit = fraction * 2.0**28 / max(w, h)
    return np.isfinite(q).all(axis=(1, 2)) & (np.abs(q) <= limit).all(axis=(1, 2))


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
@given(texture=textures(), data=st.data(), opts=options)
def test_every_mode_stays_finite_and_within_the_texels_range(texture, data, opts):
    texels, wrap_u, wrap_v = texture
    h, w, c = texels.shape
    mip = ffmip.MipMap(texels, wrap_u=wrap_u, wrap_v=wrap_v)
    # The exact box mean walks the perimeter: 10^4 UV is millions of texels.
    q = data.draw(footprints(w, h, vast=opts["mode"] != "reference"))
    r = ffmip.filter(mip, q, **opts)

    # The core's limit may sit a rounding step either side of this one.
    assert (r.path[~_within(q, mip, 1.01)] == INVALID).all(), r.path
    assert (r.path[_within(q, mip, 0.99)] != INVALID).all(), r.path
    assert not (r.colors[r.path == INVALID] != 0).any()
    assert np.isfinite(r.colors).all(), r.colors
    assert ((r.texels >= 0) & (r.texels <= texel_bound(opts))).all(), r.texels
    assert ((r.level >= 0) & (r.level <= mip.levels - 1)).all(), r.level

    lo = texels.min(axis=(0, 1)).astype(np.float64)
    hi = texels.max(axis=(0, 1)).astype(np.float64)
    if "black" in (wrap_u, wrap_v):
        lo, hi = np.minimum(lo, 0), np.maximum(hi, 0)
    tol = RANGE_ULPS * np.spacing(np.maximum(np.abs(lo), np.abs(hi)).astype(np.float32)) + SUBNORMAL_SLACK
    col = r.colors[r.path != INVALID].astype(np.float64)
    below, above = col < lo - tol, col > hi + tol
    assert not (below | above).any(), (opts["mode"], col[(below | above).any(1)][:4], lo, hi)
