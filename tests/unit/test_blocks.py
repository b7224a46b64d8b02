"""The batch loops set up footprints, and filter nearest, bilinear and
trilinear, a block of pixels at a time in vector lanes (filter.cpp,
footprint.h's make_footprints, sampling.h's plan_*): a pixel's result must
not depend on its place in a block, on the block's length (a chunk's tail) or
on its neighbours (invalid ones, ties in the labelling that fall back to the
scalar search). Each pixel filtered alone, a block of one, is the reference."""

from __future__ import annotations

import numpy as np
import pytest

import ffmip
from helpers import mixed_quads, mode_options, random_texture, same_bits

FIELDS = ("colors", "level", "texels", "path")


def block_quads() -> np.ndarray:
    """(n, 4, 2) quads: ordinary ones with, among them, invalid corners (NaN,
    infinite, beyond the UV limit) and ties in the canonical labelling (points,
    segments, repeated corners, equal u with -0 and +0), a few at each place
    in a block of 8."""
    q = mixed_quads(45, 37, 23, seed=11)
    q[3, 2, 0] = np.nan
    q[8, 0, 1] = np.inf
    q[13, 1, 0] = -1e300
    q[20] = q[20, :1]  # a point: every corner ties
    q[26, 2:] = q[26, 1::-1]  # a segment, there and back
    q[31, 1] = q[31, 0]  # the smallest corner twice
    q[33] = [[0.25, 0.5], [0.25, 0.1], [0.6, 0.1], [0.6, 0.5]]  # neighbours of the smallest equal in u
    q[37] = [[-0.0, 0.2], [0.0, 0.1], [0.4, 0.1], [0.4, 0.3]]  # signed zeros in u
    q[38] = [[0.3, 0.3], [0.3, 0.3], [0.7, 0.3], [0.7, 0.3]]  # two pairs of repeated corners
    return q


CASES = [(mode, opts) for mode in ffmip.MODES for opts in mode_options(mode)[:1]]


@pytest.fixture(scope="module", params=["repeat", "mirror", "clamp", "black"])
def mip(request):
    return ffmip.MipMap(random_texture(23, 37, 3, seed=4), wrap=request.param)


def assert_same(a, b, what):
    for field in FIELDS:
        assert same_bits(getattr(a, field), getattr(b, field)), (what, field, getattr(a, field), getattr(b, field))


@pytest.mark.parametrize("mode,opts", CASES, ids=[m for m, _ in CASES])
def test_each_pixel_as_filtered_alone(mip, mode, opts):
    q = block_quads()
    whole = ffmip.filter(mip, q, mode, threads=1, **opts)
    for k in range(len(q)):
        alone = ffmip.filter(mip, q[k:k + 1], mode, threads=1, **opts)
        for field in FIELDS:
            assert same_bits(getattr(whole, field)[k:k + 1], getattr(alone, field)), (mode, k, field)


@pytest.mark.parametrize("mode", ["nearest", "bilinear", "trilinear", "ffm", "ewa"])
def test_batches_of_every_length_and_offset(mip, mode):
    q = block_quads()
    whole = ffmip.filter(mip, q, mode, threads=1)
    for start in (0, 1, 3, 5):
        for n in range(1, 18):
            part = ffmip.filter(mip, q[start:start + n], mode, threads=1)
            for field in FIELDS:
                a = getattr(whole, field)[start:start + n]
                assert same_bits(a, getattr(part, field)), (mode, start, n, field)


def test_invalid_pixels_inside_a_block_are_invalid(mip):
    q = block_quads()
    r = ffmip.filter(mip, q, "trilinear", threads=1)
    bad = ~np.isfinite(q).all(axis=(1, 2)) | (np.abs(q) > 1e10).any(axis=(1, 2))
    assert bad.sum() == 3
    assert (r.path[bad] == r.path[np.flatnonzero(bad)[0]]).all()
    assert (r.path[~bad] != r.path[np.flatnonzero(bad)[0]]).all()
    assert (r.colors[bad] == 0).all() and (r.texels[bad] == 0).all()
