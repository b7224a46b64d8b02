"""Invariances: thread count, a pixel's neighbours in the batch, and minimal
label-dependence cases found by the properties in
test_invariance_properties.py."""

from __future__ import annotations

import numpy as np
import pytest

import ffmip

from helpers import ALL_MODES, mixed_quads, mode_options, random_texture, same_bits


@pytest.mark.parametrize("mode", ALL_MODES)
def test_thread_count_is_bit_identical(mode):
    h, w = 64, 48
    mip = ffmip.MipMap(random_texture(h, w, 4, seed=2))
    q = mixed_quads(12_000, w, h, seed=3)
    q[::997] = np.nan  # invalid pixels sprinkled through the chunks
    for kw in mode_options(mode)[:3]:
        r1 = ffmip.filter(mip, q, mode=mode, threads=1, **kw)
        # 300 quads: a batch small enough that most modes take fewer workers
        for t, n in ((2, len(q)), (0, len(q)), (3, len(q)), (3, 300)):
            rt = ffmip.filter(mip, q[:n], mode=mode, threads=t, **kw)
            for f in ("colors", "level", "texels", "path"):
                assert same_bits(getattr(r1, f)[:n], getattr(rt, f)), (mode, kw, t, n, f)


@pytest.mark.parametrize("mode", ALL_MODES)
def test_a_pixel_does_not_depend_on_its_neighbours_in_the_batch(mode):
    """A pixel's result is the same whatever comes before or after it: a
    shuffled batch gives the shuffled results, and pixels filtered one at a
    time or in pairs give what the whole batch gave, bit for bit (FFM plans
    each pixel one ahead of filtering it; invalid pixels sit among them)."""
    h, w = 37, 29
    mip = ffmip.MipMap(random_texture(h, w, 3, seed=5), "clamp")
    q = mixed_quads(2000, w, h, seed=6)
    q[::97] = np.nan
    order = np.random.default_rng(7).permutation(len(q))
    for kw in mode_options(mode)[:2]:
        whole = ffmip.filter(mip, q, mode=mode, threads=1, **kw)
        shuffled = ffmip.filter(mip, q[order], mode=mode, threads=1, **kw)
        for f in ("colors", "level", "texels", "path"):
            assert same_bits(getattr(whole, f)[order], getattr(shuffled, f)), (mode, kw, f)
        for k in list(range(0, 60, 7)) + [96, 97, 98]:
            for part in (q[k : k + 1], q[k : k + 2]):
                r = ffmip.filter(mip, part, mode=mode, threads=1, **kw)
                for f in ("colors", "level", "texels", "path"):
                    assert same_bits(getattr(whole, f)[k : k + len(part)], getattr(r, f)), (mode, kw, k, f)


def test_integer_snapping_does_not_depend_on_labels_when_a_corner_sits_at_the_centre():
    """Minimal case found by hypothesis: corner (31, 0)'s x equals the corners'
    mean x (31); the mean's rounding depends on the summation order, so the
    floor/ceil choice (and the colour) depended on which corner comes first."""
    mip = ffmip.MipMap((np.arange(64 * 48, dtype=np.float32) / 3072).reshape(64, 48), "repeat")
    q = (np.array([(3, 1), (13, -17), (31, 0), (77, 0)], np.float64) / [48, 64])[None]
    base = ffmip.filter(mip, q, mode="ffm", M=8, snapping="integer")
    for other in (np.roll(q, 1, axis=1), np.roll(q, 2, axis=1), np.roll(q, 3, axis=1), q[:, ::-1]):
        r = ffmip.filter(mip, other, mode="ffm", M=8, snapping="integer")
        assert same_bits(base.colors, r.colors), (base.colors, r.colors)


def test_reference_of_a_zero_area_v_shape_does_not_depend_on_labels():
    """Minimal case found by hypothesis: corners 0 and 2 coincide, so the quad
    is two segments (a 'V') with no area. The two longest corner spans tie, and
    the segment the reference averages along depended on the starting corner."""
    tex = np.arange(256, dtype=np.float32).reshape(16, 16)
    mip = ffmip.MipMap(tex, "clamp")
    q = (np.array([(2.5, 10.5), (2.5, 2.5), (2.5, 10.5), (10.5, 6.5)]) / 16)[None]
    got = [float(ffmip.filter(mip, x, mode="reference").colors[0, 0])
           for x in (q, np.roll(q, 1, 1), np.roll(q, 2, 1), np.roll(q, 3, 1), q[:, ::-1])]
    assert len(set(got)) == 1, got


@pytest.mark.parametrize("corners", [
    [(1, 0), (0, 1), (1, 3), (-1, 1)],  # kite, mirror-image derivatives (found by hypothesis)
    [(8, 4), (12, 8), (8, 12), (4, 8)],  # square turned 45 degrees
    [(4, 4), (12, 4), (12, 8), (4, 8)],  # axis-aligned 2:1 rectangle
    [(8, 2), (12, 8), (8, 14), (4, 8)],  # rhombus, long axis vertical
])
def test_footprint_assembly_axis_tie_does_not_depend_on_labels(corners):
    """Equal-length derivative vectors: longer_axis's tie rule (larger |x|,
    then |y|) cannot tell mirror images apart, so for the kite the probes ran
    along whichever vector came first."""
    tex = ((np.arange(256) * 37) % 101).astype(np.float32).reshape(16, 16)  # not linear
    mip = ffmip.MipMap(tex, "repeat")
    q = (np.array(corners, np.float64) / 16)[None]
    got = [float(ffmip.filter(mip, x, mode="footprint_assembly").colors[0, 0])
           for x in (q, np.roll(q, 1, 1), np.roll(q, 2, 1), np.roll(q, 3, 1), q[:, ::-1])]
    assert max(got) - min(got) < 1e-4, got


def test_two_window_split_tie_does_not_depend_on_labels():
    """Minimal case found by hypothesis: an arrow-head kite (-1, 1), (0, 0),
    (-1, -1), (-8, 0) texels has mirror-image derivative vectors (4, -1) and
    (-4, -1); ffm_adaptive's tie rule for which pair of edges to cut (Fig. 6's
    two windows) then picks a different cut for different starting corners."""
    mip = ffmip.MipMap(random_texture(16, 16, 3, seed=32), "repeat")
    q = (np.array([(-1, 1), (0, 0), (-1, -1), (-8, 0)], np.float64) / 16)[None]
    got = [ffmip.filter(mip, x, mode="ffm_adaptive", M=8, isotropy_limit=2.0, two_window_limit=1.0) for x in
           (q, np.roll(q, 1, 1), np.roll(q, 2, 1), np.roll(q, 3, 1), q[:, ::-1])]
    assert all(int(r.path[0]) == int(ffmip.FilterPath.FFM_TWO_WINDOWS) for r in got)
    cols = np.array([r.colors[0] for r in got])
    assert np.abs(cols - cols[0]).max() < 2e-5, cols
