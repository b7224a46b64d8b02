"""A constant texture comes back exactly constant (==) from every mode."""

from __future__ import annotations

import numpy as np
import pytest

import ffmip

from helpers import ALL_MODES, mixed_quads, parallelograms

VALUES = [0.7, 1 / 3, 0.1, 123.456, 1e-3, 0.0, -2.5]


def _constant(h, w, c, value):
    v = np.array([value, value * 0.5 + 0.25, 1.0 - value, 3.0][:c], np.float32)
    return np.broadcast_to(v, (h, w, c)).copy(), v


def _configs():
    for mode in ALL_MODES:
        yield mode, {}
    for M in (8, 16, 32, 64):
        for s in ("midpoint", "integer"):
            for wt in ("byte", "float"):
                yield "ffm", dict(M=M, snapping=s, weights=wt)
            yield "ffm_adaptive", dict(M=M, snapping=s)
        yield "ffm_exact", dict(M=M, exact_window="fit")
    yield "supersample", dict(supersample=3)
    yield "ewa", dict(ewa_max_anisotropy=2.0)
    yield "footprint_assembly", dict(fa_max_probes=64)


CONFIGS = list(_configs())


def _sub_texel(n, w, h, seed):
    """Magnified footprints: 1e-5..1 texel, anywhere on the texture."""
    return parallelograms(n, w, h, size=(1e-5, 1.0), aspect=(1.0, 4.0), seed=seed)


def _not_constant(mip, q, v, value, w, h):
    """(value, mode, options, pixels off, first footprint in texels, its colour)
    for every configuration that does not return exactly v."""
    bad = []
    for mode, kw in CONFIGS:
        r = ffmip.filter(mip, q, mode=mode, **kw)
        diff = (r.colors != v[None]).any(1)
        if diff.any():
            k = int(np.argmax(diff))
            bad.append((value, mode, kw, int(diff.sum()), (q[k] * [w, h]).tolist(), r.colors[k].tolist()))
    return bad


@pytest.mark.parametrize("h,w,c", [(1, 1, 1), (3, 5, 4), (7, 5, 3), (33, 17, 2), (64, 64, 1), (2, 9, 4)])
@pytest.mark.parametrize("wrap", ["repeat", "clamp"])
def test_constant_texture_is_exactly_constant(h, w, c, wrap):
    bad = []
    for value in VALUES:
        tex, v = _constant(h, w, c, value)
        mip = ffmip.MipMap(tex, wrap)
        q = np.concatenate([mixed_quads(300, w, h, seed=c), _sub_texel(100, w, h, seed=c)])
        bad += _not_constant(mip, q, v, value, w, h)
    assert not bad, f"{len(bad)} (value, mode) pairs not exactly constant, modes {sorted({b[1] for b in bad})}; first: {bad[0]}"


@pytest.mark.parametrize("h,w,c", [(61, 47, 3), (64, 80, 4), (40, 40, 1)])
def test_constant_texture_under_black_inside_the_texture(h, w, c):
    """Black changes values outside, so footprints stay well inside: centres
    >= 20 texels from every edge, sizes up to 6 x 1.5 texels (every mode's
    taps then stay on the texture)."""
    bad = []
    for value in VALUES:
        tex, v = _constant(h, w, c, value)
        mip = ffmip.MipMap(tex, "black")
        q = parallelograms(300, w, h, size=(0.3, 1.5), aspect=(1.0, 4.0), seed=c)
        rng = np.random.default_rng(c)
        centre = np.stack([rng.uniform(20, w - 20, len(q)) / w, rng.uniform(20, h - 20, len(q)) / h], 1)
        q = q - q.mean(1, keepdims=True) + centre[:, None]
        q = np.concatenate([q, _sub_texel(50, w, h, seed=1) * 0.5 + 0.25])
        bad += _not_constant(mip, q, v, value, w, h)
    assert not bad, f"{len(bad)} (value, mode) pairs not exactly constant, modes {sorted({b[1] for b in bad})}; first: {bad[0]}"


def test_reference_of_a_constant_texture_for_a_small_footprint_far_from_the_origin():
    """Minimal case: 2048 x 2048 texture of 0.5, a square 1e-3 texels wide at
    texel (1500.3, 1700.2): the exact box mean is 0.5."""
    n = 2048
    mip = ffmip.MipMap(np.full((n, n), 0.5, np.float32))
    got = {}
    for s in (1e-2, 1e-3, 1e-4):
        x, y = 1500.3, 1700.2
        q = np.array([[[x, y], [x + s, y], [x + s, y + s], [x, y + s]]]) / n
        got[s] = float(ffmip.filter(mip, q, mode="reference").colors[0, 0])
    assert all(g == 0.5 for g in got.values()), got
