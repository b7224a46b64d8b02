"""Every mode gives the same bits for the eight labellings of a quad's corners
(four starting corners, two orientations): footprint.h's make_footprints puts
every quad in one canonical labelling before any filter sees it. Also far from
the origin, where the corners' float rounding differs by label."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import require

import ffmip
from helpers import ALL_MODES, mode_options, random_texture, same_bits

hypothesis = require("hypothesis")
from hypothesis import example, given, settings, strategies as st  # noqa: E402

WRAPS = ("repeat", "clamp", "black", "mirror")
TEXTURES = {}


def relabellings(q: np.ndarray) -> list[np.ndarray]:
    """The eight labellings of (n, 4, 2) quads: each rotation, each reversed."""
    out = []
    for start in range(4):
        rolled = np.roll(q, -start, axis=1)
        out += [rolled, rolled[:, ::-1]]
    return out


def _mip(shape, wrap_u, wrap_v):
    key = (shape, wrap_u, wrap_v)
    if key not in TEXTURES:
        h, w, c = shape
        TEXTURES[key] = ffmip.MipMap(random_texture(h, w, c, seed=h * w + c), wrap_u=wrap_u, wrap_v=wrap_v)
    return TEXTURES[key]


def assert_same_for_every_labelling(mip, q, mode, **options):
    base = ffmip.filter(mip, q, mode=mode, **options)
    for k, other in enumerate(relabellings(q)[1:], 1):
        r = ffmip.filter(mip, other, mode=mode, **options)
        for field in ("colors", "level", "texels", "path"):
            a, b = getattr(base, field), getattr(r, field)
            assert same_bits(a, b), (mode, options, k, field, a, b)


corner = st.tuples(st.floats(-3, 3), st.floats(-3, 3))
offsets = st.sampled_from([(0.0, 0.0), (1e6, 0.0), (0.0, -1e6), (1e6 + 0.37, 1e6 - 0.61), (-12345.678, 9876.5)])
scales = st.sampled_from([1e-4, 0.01, 0.1, 1.0, 40.0])


@pytest.mark.parametrize("mode", ALL_MODES)
@settings(max_examples=25)
@given(shape=st.sampled_from([(16, 16, 3), (6, 23, 1), (1, 1, 2), (37, 5, 4)]), wrap_u=st.sampled_from(WRAPS),
       wrap_v=st.sampled_from(WRAPS), corners=st.lists(corner, min_size=4, max_size=4), offset=offsets,
       scale=scales)
@example(shape=(16, 16, 3), wrap_u="clamp", wrap_v="clamp", corners=[(0, 0), (1, 0), (1, 1), (0, 1)],
         offset=(1e6 + 0.37, 1e6 - 0.61), scale=0.1)
def test_every_labelling_gives_the_same_bits(mode, shape, wrap_u, wrap_v, corners, offset, scale):
    mip = _mip(shape, wrap_u, wrap_v)
    h, w, _ = shape
    q = (np.array(corners) * scale / [w, h] + offset)[None]
    for options in mode_options(mode):
        assert_same_for_every_labelling(mip, q, mode, **options)


@pytest.mark.parametrize("mode", ALL_MODES)
def test_lattice_quads_with_ties_give_the_same_bits(mode):
    """Corners on texel corners and grid lines, coincident and collinear
    corners, signed zeros: the tie rules see the same corners too."""
    mip = _mip((16, 16, 3), "repeat", "black")
    rng = np.random.default_rng(7)
    q = rng.integers(-20, 40, (200, 4, 2)) / 16.0
    q[:20, 1] = q[:20, 0]  # coincident corners
    q[20:40, 2] = (q[20:40, 1] + q[20:40, 3]) / 2  # a corner on the other diagonal
    q[40:60] = np.where(q[40:60] == 0, -0.0, q[40:60])
    for options in mode_options(mode):
        assert_same_for_every_labelling(mip, q, mode, **options)
