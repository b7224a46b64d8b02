"""The exact reference's running sums take what their budget allows
(RowPrefix::budget, docs/memory.md): measured as the growth of a fresh
process's peak resident memory over its first reference call (the MipMap
already built), against the texture's size; sums kept at every stride give
the bits of sums kept at every column, and the exact mean; and
benchmarks/memory.py, which docs/memory.md quotes, runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ffmip
import reference_impl as R
from ffmip import _native
from helpers import BENCHMARKS, convex_quads, random_texture, run_benchmark

CHILD = r"""
import json, sys
import numpy as np
import ffmip
from ffmip import _native
sys.path.insert(0, sys.argv[3])
from memory import peak_mib

def peak():
    return peak_mib() * 2**20  # bytes

channels = int(sys.argv[1])
_native.set_reference_sums_budget(int(sys.argv[2]))
texels = np.random.default_rng(0).random((2048, 2048, channels), dtype=np.float32)
mip = ffmip.MipMap(texels)
# Footprints whose edges reach every row of the texture.
u = np.linspace(0.0, 1.0, 33)
quads = np.array([[[a, 0.0], [b, 0.0], [b, 1.0], [a, 1.0]] for a, b in zip(u[:-1], u[1:])])
before = peak()
ffmip.filter(mip, quads, "reference")
print(json.dumps({"grew": peak() - before, "texture": texels.nbytes}))
"""


def _under_address_sanitizer() -> bool:
    """Whether AddressSanitizer's runtime is loaded (`./run sanitize` preloads
    it, and the children inherit it): its shadow memory and its quarantine of
    freed blocks then make a resident size measure the sanitizer."""
    try:
        return "libasan" in Path("/proc/self/maps").read_text()
    except OSError:
        return False


measures_memory = pytest.mark.skipif(_under_address_sanitizer(),
                                     reason="resident sizes under AddressSanitizer are not ffmip's")


def _growth(channels: int, budget: int) -> dict:
    run = subprocess.run([sys.executable, "-c", CHILD, str(channels), str(budget), str(BENCHMARKS)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout)


def _sums_bytes(h: int, w: int, c: int, shift: int) -> int:
    """Bytes of a h x w texture's sums of c channels kept every 2^shift
    columns and at each row's end, as RowPrefix keeps them."""
    return h * (((w - 1) >> shift) + 2) * c * 8


@pytest.fixture
def budget():
    """Sets RowPrefix's budget for sums built in this test (bytes), and puts
    the default back after it."""
    previous = _native.reference_sums_budget()
    yield _native.set_reference_sums_budget
    _native.set_reference_sums_budget(previous)


@measures_memory
def test_reference_sums_keep_every_column_of_2048_rgba_by_default():
    # 2048 x 2048 (the map scene's texture): sums at every column take 8 bytes
    # a channel a texel, twice the float32 texture: 32 MiB for one channel,
    # 128 MiB for four, within the default budget. (A MiB or so more is the
    # call itself.)
    for channels in (1, 4):
        r = _growth(channels, _native.reference_sums_budget())
        assert r["grew"] < _sums_bytes(2048, 2048, channels, 0) + (4 << 20), r
        assert r["grew"] > _sums_bytes(2048, 2048, channels, 1), r  # not kept every 2nd column


@measures_memory
def test_reference_sums_beyond_the_budget_cost_an_eighth_of_the_texture():
    # No budget at all: kept every 16 columns, the sums cost an eighth of the
    # texture, 2 or 8 MiB here.
    for channels in (1, 4):
        r = _growth(channels, 0)
        assert r["grew"] < r["texture"] / 4, r


def test_memory_benchmark_reports_each_mode_it_is_given():
    run = run_benchmark("memory.py", "--size", "64", "--pixels", "4", "--modes", "nearest,reference")
    rows = [line.split()[0] for line in run.stdout.splitlines()[2:4]]
    assert rows == ["nearest", "reference"] and "ffm's tables" in run.stdout


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "black"])
def test_sums_kept_every_16_columns_give_the_exact_box_mean(wrap, budget):
    # One channel, 2048 x 1100, no budget: kept every 16 columns.
    h, w = 1100, 2048
    budget(0)
    mip = ffmip.MipMap(random_texture(h, w, 1, seed=7), wrap)
    q = convex_quads(60, w, h, seed=12, size=(0.2, 40.0), centre=(-0.01, 1.01))
    r = ffmip.filter(mip, q, mode="reference")
    for k in range(len(q)):
        np.testing.assert_allclose(r.colors[k], R.box_mean(mip.level(0), q[k], wrap, wrap), atol=2e-6)


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "black", "mirror"])
def test_sums_at_every_stride_give_the_bits_of_every_column(wrap, budget):
    # Four channels, 600 x 1024, each budget just large enough for its stride.
    # Thin footprints across the seams change row at nearly every piece and
    # step both ways along rows, so the walk's cursors over the kept blocks
    # (reference.cpp) start, extend and re-read blocks, left and right of the
    # texture as well as inside.
    h, w = 600, 1024
    texels = random_texture(h, w, 4, seed=3)
    q = convex_quads(200, w, h, seed=5, size=(0.2, 3.0), aspect=(4.0, 32.0), centre=(-0.01, 1.01))
    colors = {}
    for shift in range(5):
        budget(_sums_bytes(h, w, 4, shift))
        colors[shift] = ffmip.filter(ffmip.MipMap(texels, wrap), q, mode="reference").colors
        np.testing.assert_array_equal(colors[shift], colors[0], err_msg=f"kept every {1 << shift} columns")
    if wrap == "mirror":
        return  # reference_impl has no mirror; test_mirror_wrap.py checks its mean
    mip = ffmip.MipMap(texels, wrap)
    for k in range(0, len(q), 7):
        np.testing.assert_allclose(colors[4][k], R.box_mean(mip.level(0), q[k], wrap, wrap), atol=2e-6)
