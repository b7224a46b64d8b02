"""benchmarks/adaptive_policy.py and the near-field staircase: on the demo's
view ffm draws steps on the near checker edges (the issue's staircase) that
ffm_adaptive's defaults leave to trilinear."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ffmip
from ffmip import synthetic

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import adaptive_policy  # noqa: E402

@pytest.fixture(scope="module")
def view():
    mip = ffmip.MipMap(synthetic.checkerboard(adaptive_policy.TEXTURE, adaptive_policy.SQUARES))
    quads, mask = synthetic.plane_view(300, 300)
    return mip, quads[mask]


def _same(a, b):
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("colors", "level", "texels", "path"))


def test_near_field_staircase(view):
    mip, quads = view
    configs = [("trilinear", "trilinear", {}), ("ffm", "ffm", {}), ("ffm_adaptive", "ffm_adaptive", {})]
    st = adaptive_policy.staircase(mip, quads, configs)
    assert st["pixels"] > 1000
    # ffm's snapping draws steps on the edges that trilinear blurs smoothly
    assert st["ffm"] > 1.1 * st["trilinear"]
    # the paper's policy sends those pixels to trilinear
    assert st["ffm_adaptive"] <= st["trilinear"] * 1.001


def test_benchmark_runs_and_reports_the_sweep(tmp_path):
    out = tmp_path / "adaptive.json"
    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "adaptive_policy.py"), "--scene", "analytic",
                          "--size", "48", "--footprints", "100", "--repeats", "1", "--json", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "Paper (Fig. 9): 275,334 pixels" in run.stdout and "Near-field staircase" in run.stdout
    d = json.loads(out.read_text())
    assert len(d["sweep"]) == len(adaptive_policy.ISOTROPY_LIMITS) * len(adaptive_policy.TWO_WINDOW_LIMITS)
    assert set(d["costs"]) == {"isotropic", "aniso_4", "aniso_16", "grazing_plane"}
    assert {r["config"] for r in d["pareto"]} >= {"trilinear", "ffm M=16"}


def test_distribution_groups_every_path():
    P = ffmip.FilterPath
    paths = np.array([P.BILINEAR, P.TRILINEAR, P.FFM, P.FFM_TWO_WINDOWS, P.FFM_COLLAPSED, P.LEVEL_FALLBACK], np.uint8)
    d = adaptive_policy.distribution(paths)
    assert d["trilinear"] == pytest.approx(2 / 6) and d["ffm"] == pytest.approx(1 / 6)
    assert d["two_windows"] == pytest.approx(1 / 6) and d["ffm_total"] == pytest.approx(4 / 6)
    assert d["other"] == {"FFM_COLLAPSED": pytest.approx(1 / 6), "LEVEL_FALLBACK": pytest.approx(1 / 6)}
