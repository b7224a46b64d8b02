"""The exact reference's running sums cost a small fraction of the texture:
measured as the growth of a fresh process's peak resident memory over its
first reference call (the MipMap already built), against the texture's size;
the sums kept every 16 columns give the exact mean; and benchmarks/memory.py,
which docs/memory.md quotes, runs."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import ffmip
import reference_impl as R
from helpers import convex_quads, random_texture, run_benchmark

CHILD = r"""
import json, resource, sys
import numpy as np
import ffmip

def peak():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # bytes (Linux: KiB)

channels = int(sys.argv[1])
texels = np.random.default_rng(0).random((2048, 2048, channels), dtype=np.float32)
mip = ffmip.MipMap(texels)
# Footprints whose edges reach every row of the texture.
u = np.linspace(0.0, 1.0, 33)
quads = np.array([[[a, 0.0], [b, 0.0], [b, 1.0], [a, 1.0]] for a, b in zip(u[:-1], u[1:])])
before = peak()
ffmip.filter(mip, quads, "reference")
print(json.dumps({"grew": peak() - before, "texture": texels.nbytes}))
"""


def _growth(channels: int) -> dict:
    run = subprocess.run([sys.executable, "-c", CHILD, str(channels)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout)


def test_reference_sums_cost_under_a_quarter_of_the_texture():
    # Sums at every column cost 8 bytes a channel a texel, twice the float32
    # texture: 32 MiB here for one channel, 128 MiB for four. Kept every 16
    # columns they cost an eighth of the texture, 2 or 8 MiB (and the process
    # a MiB or so more for the call itself).
    for channels in (1, 4):
        r = _growth(channels)
        assert r["grew"] < r["texture"] / 4, r


def test_memory_benchmark_reports_each_mode_it_is_given():
    run = run_benchmark("memory.py", "--size", "64", "--pixels", "4", "--modes", "nearest,reference")
    rows = [line.split()[0] for line in run.stdout.splitlines()[2:4]]
    assert rows == ["nearest", "reference"] and "ffm's tables" in run.stdout


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "black"])
def test_sums_kept_every_16_columns_give_the_exact_box_mean(wrap):
    # One channel, 2048 x 1100: sums at every column would take 18 MB, over
    # RowPrefix::kFullBytes, so they are kept every 16 columns (smaller
    # textures, as every other test's, keep them at every column).
    h, w = 1100, 2048
    mip = ffmip.MipMap(random_texture(h, w, 1, seed=7), wrap)
    q = convex_quads(60, w, h, seed=12, size=(0.2, 40.0), centre=(-0.01, 1.01))
    r = ffmip.filter(mip, q, mode="reference")
    for k in range(len(q)):
        np.testing.assert_allclose(r.colors[k], R.box_mean(mip.level(0), q[k], wrap, wrap), atol=2e-6)


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "black"])
def test_sparse_sums_of_four_channels_on_thin_footprints(wrap):
    # Four channels, 600 x 1024: sums at every column would take 19.7 MB, so
    # they are kept every 16 columns. Thin footprints across the seams change
    # row at nearly every piece and step both ways along rows, so the walk's
    # cursors over the kept blocks (reference.cpp) start, extend and re-read
    # blocks, left and right of the texture as well as inside.
    h, w = 600, 1024
    mip = ffmip.MipMap(random_texture(h, w, 4, seed=3), wrap)
    q = convex_quads(30, w, h, seed=5, size=(0.2, 3.0), aspect=(4.0, 32.0), centre=(-0.01, 1.01))
    r = ffmip.filter(mip, q, mode="reference")
    for k in range(len(q)):
        np.testing.assert_allclose(r.colors[k], R.box_mean(mip.level(0), q[k], wrap, wrap), atol=2e-6)
