"""FFM's plan on the footprints where its choices are closest (ffm_plan.cpp):
needles whose ideal shape a* lies off the end of the table shapes (the last
shape then stands for both candidates), footprints that no shape holds below
the top level or at all, sub-texel ones whose corners all snap into one texel,
and integer snapping's one-level-finer start. Every output of ffm, ffm_adaptive
and ffm_exact on them must keep the bits of the scalar plan it replaced (the
build at 17d4acf): the digest below was computed with that build and checked
with this one."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

import ffmip

# sha256 of every output array, computed by the build at 17d4acf.
EXPECTED = "93f203ec7e679b1608b8fde8c43a7d9e5af94684534863665a2400c3d58c7d52"


def _edge_quads() -> np.ndarray:
    """(n, 4, 2) UV quads: needles of aspect 10 to 1e6 at several angles,
    sub-texel and texture-sized parallelograms, and a few that wrap many times."""
    rng = np.random.default_rng(19)
    quads = []
    for aspect in (10.0, 1e2, 1e3, 1e4, 1e6):
        for angle in np.linspace(0.0, np.pi, 13):
            for length in (0.02, 0.3, 3.0):
                c = rng.random(2)
                u = length * np.array([np.cos(angle), np.sin(angle)])
                v = (length / aspect) * np.array([-np.sin(angle), np.cos(angle)])
                quads.append([c - u - v, c + u - v, c + u + v, c - u + v])
    for size in (1e-4, 1e-3, 0.7, 1.0, 2.5, 40.0):
        for _ in range(12):
            c = rng.random(2)
            a, b = rng.normal(size=2) * size, rng.normal(size=2) * size
            quads.append([c, c + a, c + a + b, c + b])
    return np.ascontiguousarray(np.array(quads, dtype=np.float64))


def _digest() -> str:
    h = hashlib.sha256()
    quads = _edge_quads()
    texture = np.random.default_rng(3).random((48, 80, 4)).astype(np.float32)
    for wrap in ("repeat", "clamp"):
        mip = ffmip.MipMap(texture, wrap=wrap)
        for mode in ("ffm", "ffm_adaptive", "ffm_exact"):
            for M in (8, 16, 32, 64):
                for snapping in ("midpoint", "integer"):
                    extra = [{}, dict(exact_window="fit")] if mode == "ffm_exact" else [{}]
                    for opts in extra:
                        r = ffmip.filter(mip, quads, mode, M=M, snapping=snapping, threads=1, **opts)
                        for a in (r.colors, r.level, r.texels, r.path):
                            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def test_plan_edges_keep_the_scalar_plans_bits():
    assert _digest() == EXPECTED


if __name__ == "__main__":
    print(_digest())
