"""Property (hypothesis): FFM and ffm_exact against the numpy
re-implementation in reference_impl.py on footprints whose corners lie on a
texel lattice (grid lines, coincident and collinear corners), where the tie
rules decide."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require

hypothesis = require("hypothesis")
from hypothesis import given, settings, strategies as st  # noqa: E402

import ffmip  # noqa: E402

import reference_impl as R  # noqa: E402
from helpers import levels_of, random_texture  # noqa: E402

_LATTICE_MIPS = {}


def _lattice_mip(h, w, wrap):
    if (h, w, wrap) not in _LATTICE_MIPS:
        _LATTICE_MIPS[h, w, wrap] = ffmip.MipMap(random_texture(h, w, 2, seed=h * w), wrap)
    return _LATTICE_MIPS[h, w, wrap]


@settings(max_examples=150)
@hypothesis.example(corners=[(0, 10), (20, 20), (5, 46), (20, 20)], denom=1, M=32, snapping="midpoint",
                    tex=(24, 40), wrap="repeat")  # a 'V' with rounding-level area: the reference must skip it
# Needles longer than the texture under repeat, with corners on grid lines: numpy
# must shift by whole periods exactly as footprint.h does, or the corners round
# to the other side of a line (found by hypothesis).
@hypothesis.example(corners=[(-1, 0), (49, 0), (56, 0), (56, 0)], denom=1, M=16, snapping="midpoint",
                    tex=(24, 40), wrap="repeat")
@hypothesis.example(corners=[(0, 0), (49, 0), (55, -1), (56, 0)], denom=1, M=16, snapping="midpoint",
                    tex=(24, 40), wrap="repeat")
@hypothesis.example(corners=[(0, 0), (47, 0), (56, 0), (57, -1)], denom=1, M=16, snapping="midpoint",
                    tex=(24, 40), wrap="repeat")
@hypothesis.example(corners=[(5, 0), (0, 0), (0, 0), (0, 1)], denom=1, M=8, snapping="midpoint",
                    tex=(16, 16), wrap="repeat")  # collapsed, bimedians of equal length: the tie rule
@given(corners=st.lists(st.tuples(st.integers(-20, 60), st.integers(-20, 60)), min_size=4, max_size=4),
       denom=st.sampled_from([1, 2, 4]), M=st.sampled_from([8, 16, 32, 64]),
       snapping=st.sampled_from(["midpoint", "integer"]), tex=st.sampled_from([(16, 16), (24, 40), (3, 5)]),
       wrap=st.sampled_from(["repeat", "clamp", "black"]))
def test_ffm_and_ffm_exact_match_numpy_on_lattice_corners(corners, denom, M, snapping, tex, wrap):
    h, w = tex
    mip = _lattice_mip(h, w, wrap)
    levels = levels_of(mip)
    q = np.array(corners, np.float64) / denom / [w, h]
    r = ffmip.filter(mip, q[None], mode="ffm", M=M, snapping=snapping, weights="float")
    d = R.ffm(levels, q, M, snapping, "float", wrap, wrap)
    assert ffmip.FilterPath(int(r.path[0])).name == d["path"]
    assert r.level[0] == pytest.approx(d["level"], abs=1e-5)
    np.testing.assert_allclose(r.colors[0], d["color"], atol=1e-5)
    qt = R.period_shift(q, wrap, wrap) * [w, h]
    extent = float(np.ptp(qt, axis=0).max())
    # simple quads with area (zero-area ones take the documented edge mean;
    # rounding can leave a coincident-corner 'V' with ~1e-15 of area)
    if R.polygon_area(qt) > 1e-9 * extent * extent and len(R.quad_lobes(qt)) == 1:
        e = ffmip.filter(mip, q[None], mode="ffm_exact", M=M)
        de = R.ffm_exact(levels, q, M, "eq11", wrap, wrap)
        if de is not None:
            np.testing.assert_allclose(e.colors[0], de[0], atol=2e-5)
