"""Only what the footprints use is built: levels 1 and up wait for a mode
that reads them, and tables for a shape a batch needs."""

from __future__ import annotations

import numpy as np
import pytest

import ffmip
from helpers import random_texture, same_bits

LEVEL0_MODES = ["nearest", "bilinear", "reference", "supersample"]
PYRAMID_MODES = ["trilinear", "footprint_assembly", "ffm", "ffm_adaptive", "ffm_exact", "ewa"]


def _quads(scale=1.0):
    """One 4.8 x 1.3 texel footprint (times ``scale``) on a 48 x 64 texture."""
    c = np.array([0.4, 0.6])
    d = np.array([[-0.05, -0.01], [0.05, -0.01], [0.05, 0.01], [-0.05, 0.01]]) * scale
    return (c + d)[None]


def test_level0_modes_do_not_build_the_pyramid():
    mip = ffmip.MipMap(random_texture(64, 48, 3, seed=2))
    assert mip.levels == 7 and not mip.pyramid_built
    for mode in LEVEL0_MODES:
        ffmip.filter(mip, _quads(), mode=mode)
    assert not mip.pyramid_built
    assert mip.level_shape(3) == (8, 6)  # sizes are known without the texels


@pytest.mark.parametrize("mode", PYRAMID_MODES)
def test_modes_that_read_levels_build_the_pyramid_on_first_use(mode):
    """The first call builds levels 1 and up; later calls, and level(), see the
    same pyramid as one built by level() before any filtering. (That it is
    built only once, mipmap.cpp's call_once, is not visible from Python.)"""
    tex = random_texture(64, 48, 3, seed=2)
    mip = ffmip.MipMap(tex)
    assert not mip.pyramid_built
    q = _quads(scale=4.0)  # large enough for every mode to read a level above 0
    a = ffmip.filter(mip, q, mode=mode)
    assert mip.pyramid_built
    assert a.level[0] >= 1, a.level
    b = ffmip.filter(mip, q, mode=mode)
    assert same_bits(a.colors, b.colors) and same_bits(a.level, b.level)
    first = ffmip.MipMap(tex)
    levels = [first.level(l) for l in range(first.levels)]
    assert all(same_bits(mip.level(l), levels[l]) for l in range(mip.levels))
    assert same_bits(ffmip.filter(first, q, mode=mode).colors, a.colors)


def test_reading_a_level_builds_the_pyramid_and_matches_the_reduction():
    tex = random_texture(6, 6, 1, seed=4)
    mip = ffmip.MipMap(tex)
    np.testing.assert_array_equal(mip.level(0), tex)
    assert not mip.pyramid_built
    l1 = mip.level(1)
    assert mip.pyramid_built
    np.testing.assert_allclose(l1[..., 0], tex[..., 0].reshape(3, 2, 3, 2).mean(axis=(1, 3)), rtol=1e-6)
