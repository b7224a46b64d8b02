"""Accuracy sanity against the exact reference (not the benchmark): the
grazing plane's minified pixels on a photograph-like texture."""

from __future__ import annotations

import numpy as np
import pytest

import ffmip
from ffmip import synthetic


@pytest.fixture(scope="module")
def plane():
    mip = ffmip.MipMap(synthetic.value_noise(512))
    quads, mask = synthetic.plane_view()
    q = quads[mask]
    minified = ffmip.filter(mip, q, mode="trilinear").level > 0
    q = q[minified]
    assert len(q) > 50_000
    ref = ffmip.filter(mip, q, mode="reference").colors[:, :3].astype(np.float64)
    return mip, q, ref


def _rmse(plane, mode, **kw):
    mip, q, ref = plane
    c = ffmip.filter(mip, q, mode=mode, **kw).colors[:, :3]
    return float(np.sqrt(np.mean((c - ref) ** 2)))


def test_ffm_m16_beats_trilinear(plane):
    assert _rmse(plane, "ffm", M=16) < _rmse(plane, "trilinear")


def test_ffm_exact_m16_below_half_of_trilinear(plane):
    assert _rmse(plane, "ffm_exact", M=16) < 0.5 * _rmse(plane, "trilinear")


def test_more_texels_help_ffm(plane):
    e = [_rmse(plane, "ffm", M=M) for M in (16, 32, 64)]
    assert e[0] > e[1] > e[2], e


def test_float_and_byte_weights_are_close(plane):
    # NOTES.md: byte weights change the error by little
    b, f = _rmse(plane, "ffm", M=16, weights="byte"), _rmse(plane, "ffm", M=16, weights="float")
    assert abs(b - f) < 0.05 * f, (b, f)


def test_midline_for_thin_footprints_beats_the_tables(plane):
    # filter_modes.py measures how much, on every set and both textures
    assert _rmse(plane, "ffm", M=16, midline_width=1.0) < 0.9 * _rmse(plane, "ffm", M=16)


def test_integer_snapping_beats_midpoint_snapping(plane):
    # the paper: mid-point snapping "is not as accurate as using the integer
    # positions"; with each corner moved to the nearest grid corner it is not
    assert _rmse(plane, "ffm", M=16, snapping="integer") < 0.97 * _rmse(plane, "ffm", M=16)
