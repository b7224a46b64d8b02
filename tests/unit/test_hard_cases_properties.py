"""Property (hypothesis): any finite footprint, including the corners that
break naive code (subnormal, +-1e-300, on grid lines, far outside), gives a
finite colour within the texture's range from every mode, never INVALID."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require

require("hypothesis")
from hypothesis import example, given, settings, strategies as st  # noqa: E402

import ffmip  # noqa: E402

from helpers import ALL_MODES, random_texture  # noqa: E402

P = ffmip.FilterPath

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
