"""ffm_adaptive's preset="best" and benchmarks/adaptive_policy.py: the preset
is its documented fields, and on the demo's view it draws the near-field
checker edges no worse than ffm (the staircase the issue saw) and trilinear."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import ffmip
from ffmip import synthetic
from helpers import run_benchmark

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import adaptive_policy  # noqa: E402

# FilterOptions.preset's doc in options.h names these values.
BEST = {"isotropy_limit": 1.5, "two_window_limit": 16.0, "snapping": "midpoint", "midline_width": 1.0}


@pytest.fixture(scope="module")
def view():
    mip = ffmip.MipMap(synthetic.checkerboard(adaptive_policy.TEXTURE, adaptive_policy.SQUARES))
    quads, mask = synthetic.plane_view(300, 300)
    return mip, quads[mask]


def _same(a, b):
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("colors", "level", "texels", "path"))


def test_best_is_its_documented_fields_whatever_they_are_given_as(view):
    mip, quads = view
    best = ffmip.filter(mip, quads, "ffm_adaptive", preset="best")
    assert _same(best, ffmip.filter(mip, quads, "ffm_adaptive", **BEST))
    assert _same(best, ffmip.filter(mip, quads, "ffm_adaptive", preset="best", isotropy_limit=30.0, midline_width=0.0,
                                     snapping="integer", two_window_limit=1.0))
    assert not _same(best, ffmip.filter(mip, quads, "ffm_adaptive"))
    for doc_value in ("isotropy_limit 1.5", "two_window_limit 16", "snapping midpoint", "midline_width 1 "):
        assert doc_value in ffmip.FilterOptions.__dataclass_fields__["preset"].metadata["doc"]


def test_other_modes_ignore_the_preset(view):
    mip, quads = view
    for mode in ("ffm", "trilinear"):
        assert _same(ffmip.filter(mip, quads[:5000], mode, preset="best"), ffmip.filter(mip, quads[:5000], mode))


def test_near_field_staircase(view):
    mip, quads = view
    configs = [("trilinear", "trilinear", {}), ("ffm", "ffm", {}), ("ffm_adaptive", "ffm_adaptive", {}),
               ("best", "ffm_adaptive", {"preset": "best"})]
    st = adaptive_policy.staircase(mip, quads, configs)
    assert st["pixels"] > 1000
    # ffm's snapping draws steps on the edges that trilinear blurs smoothly
    assert st["ffm"] > 1.1 * st["trilinear"]
    # the paper's policy sends those pixels to trilinear; the preset filters them better still
    assert st["ffm_adaptive"] <= st["trilinear"] * 1.001
    assert st["best"] < st["ffm"] and st["best"] < st["trilinear"]


def test_benchmark_runs_and_reports_the_sweep(tmp_path):
    out = tmp_path / "adaptive.json"
    run = run_benchmark("adaptive_policy.py", "--scene", "analytic", "--size", "48", "--footprints", "100",
                        "--repeats", "1", "--json", str(out))
    assert "Paper (Fig. 9): 275,334 pixels" in run.stdout and "Near-field staircase" in run.stdout
    d = json.loads(out.read_text())
    assert len(d["sweep"]) == len(adaptive_policy.ISOTROPY_LIMITS) * len(adaptive_policy.TWO_WINDOW_LIMITS)
    assert set(d["costs"]) == {"isotropic", "aniso_4", "aniso_16", "grazing_plane"}
    assert {r["config"] for r in d["pareto"]} >= {"trilinear", "ffm M=16", "preset=best"}


def test_distribution_groups_every_path():
    P = ffmip.FilterPath
    paths = np.array([P.BILINEAR, P.TRILINEAR, P.FFM, P.FFM_TWO_WINDOWS, P.FFM_COLLAPSED, P.LEVEL_FALLBACK], np.uint8)
    d = adaptive_policy.distribution(paths)
    assert d["trilinear"] == pytest.approx(2 / 6) and d["ffm"] == pytest.approx(1 / 6)
    assert d["two_windows"] == pytest.approx(1 / 6) and d["ffm_total"] == pytest.approx(4 / 6)
    assert d["other"] == {"FFM_COLLAPSED": pytest.approx(1 / 6), "LEVEL_FALLBACK": pytest.approx(1 / 6)}
