"""Only what the footprints use is built: levels 1 and up wait for a mode
that reads them, and tables for a shape a batch needs."""

from __future__ import annotations

import numpy as np
import pytest

import ffmip
from helpers import random_texture

LEVEL0_MODES = ["nearest", "bilinear", "reference", "supersample"]
PYRAMID_MODES = ["trilinear", "footprint_assembly", "ffm", "ffm_adaptive", "ffm_exact", "ewa"]


def _quads():
    c = np.array([0.4, 0.6])
    return np.array([[c + [-0.05, -0.01], c + [0.05, -0.01], c + [0.05, 0.01], c + [-0.05, 0.01]]])


def test_level0_modes_do_not_build_the_pyramid():
    mip = ffmip.MipMap(random_texture(64, 48, 3, seed=2))
    assert mip.levels == 7 and not mip.pyramid_built
    for mode in LEVEL0_MODES:
        ffmip.filter(mip, _quads(), mode=mode)
    assert not mip.pyramid_built
    assert mip.level_shape(3) == (8, 6)  # sizes are known without the texels


@pytest.mark.parametrize("mode", PYRAMID_MODES)
def test_modes_that_read_levels_build_the_pyramid_once(mode):
    mip = ffmip.MipMap(random_texture(64, 48, 3, seed=2))
    a = ffmip.filter(mip, _quads(), mode=mode)
    assert mip.pyramid_built
    b = ffmip.filter(mip, _quads(), mode=mode)
    assert np.array_equal(a.colors, b.colors)


def test_reading_a_level_builds_the_pyramid_and_matches_the_reduction():
    tex = random_texture(6, 6, 1, seed=4)
    mip = ffmip.MipMap(tex)
    np.testing.assert_array_equal(mip.level(0), tex)
    assert not mip.pyramid_built
    l1 = mip.level(1)
    assert mip.pyramid_built
    np.testing.assert_allclose(l1[..., 0], tex[..., 0].reshape(3, 2, 3, 2).mean(axis=(1, 3)), rtol=1e-6)
