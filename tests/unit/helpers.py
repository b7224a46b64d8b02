"""Footprint generators and small utilities shared by the unit tests."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

import ffmip

ALL_MODES = tuple(ffmip.MODES)
BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def run_benchmark(script: str, *args: str) -> subprocess.CompletedProcess:
    """Runs ``benchmarks/<script>`` with ``args`` in this interpreter and
    asserts it exits 0 (showing the end of its stderr if not)."""
    run = subprocess.run([sys.executable, str(BENCHMARKS / script), *args], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    return run


def default_sigint() -> None:
    """A ``preexec_fn`` for a child that a test sends SIGINT as a terminal's
    Ctrl-C would: SIGINT back to its default disposition. A runner started
    without job control (``cmd &`` in a script) passes it on ignored, and
    Python then installs no KeyboardInterrupt handler, so the child would never
    see the signal the test is about."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def random_texture(h: int, w: int, c: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).random((h, w, c)).astype(np.float32)


def parallelograms(n: int, tex_w: int, tex_h: int, size=(0.3, 20.0), aspect=(1.0, 8.0),
                   centre=(0.0, 1.0), seed: int = 0) -> np.ndarray:
    """n rotated rectangles in UV: minor side log-uniform in ``size`` level-0
    texels, major side ``aspect`` times that (log-uniform), random angle."""
    rng = np.random.default_rng(seed)
    minor = np.exp(rng.uniform(np.log(size[0]), np.log(size[1]), n))
    major = minor * np.exp(rng.uniform(np.log(aspect[0]), np.log(aspect[1]), n))
    th = rng.uniform(0, np.pi, n)
    c = rng.uniform(centre[0], centre[1], (n, 2))
    ax = np.stack([np.cos(th) * major / tex_w, np.sin(th) * major / tex_h], 1) / 2
    ay = np.stack([-np.sin(th) * minor / tex_w, np.cos(th) * minor / tex_h], 1) / 2
    return np.stack([c - ax - ay, c + ax - ay, c + ax + ay, c - ax + ay], 1)


def convex_quads(n: int, tex_w: int, tex_h: int, seed: int = 0, **kw) -> np.ndarray:
    """Parallelograms with each corner pulled towards or away from the centre
    a little: convex, non-affine (perspective-like) quads, counter-clockwise."""
    rng = np.random.default_rng(seed + 1000)
    q = parallelograms(n, tex_w, tex_h, seed=seed, **kw)
    c = q.mean(1, keepdims=True)
    return c + (q - c) * rng.uniform(0.75, 1.25, (n, 4, 1))


def mixed_quads(n: int, tex_w: int, tex_h: int, seed: int = 0) -> np.ndarray:
    """Parallelograms, perspective-like quads and random (possibly non-convex or
    crossing) quads of sizes from sub-texel to a few dozen texels."""
    rng = np.random.default_rng(seed + 2000)
    k = n // 3
    a = parallelograms(k, tex_w, tex_h, seed=seed, centre=(-0.5, 1.5))
    b = convex_quads(k, tex_w, tex_h, seed=seed + 1, centre=(-0.5, 1.5))
    s = np.exp(rng.uniform(np.log(0.2), np.log(30), n - 2 * k))[:, None, None]
    c = rng.uniform(-0.5, 1.5, (n - 2 * k, 1, 2)) + rng.normal(0, 1, (n - 2 * k, 4, 2)) * s / [tex_w, tex_h]
    return np.concatenate([a, b, c])


def mode_options(mode: str) -> list[dict]:
    """Option sets that exercise a mode: FFM's M, snapping and midline width for
    the ffm modes, the defaults ({}) for the others."""
    if not mode.startswith("ffm"):
        return [{}]
    return [dict(M=M, snapping=s) for M in (8, 16, 64) for s in ("midpoint", "integer")] + [dict(M=16, midline_width=1.0)]


def levels_of(mip: "ffmip.MipMap") -> list[np.ndarray]:
    return [mip.level(l) for l in range(mip.levels)]


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
