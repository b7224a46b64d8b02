"""The speed/error benchmark still runs end to end (tiny sizes; what it
measures is not asserted here: timings are never tests)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_filter_modes_benchmark_runs(tmp_path):
    out = tmp_path / "bench.json"
    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "filter_modes.py"), "--repeats", "1",
                          "--footprints", "200", "--json", str(out)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "### Claims and targets" in run.stdout
    results = json.loads(out.read_text())
    assert set(results) == {"checkerboard", "value_noise"}
    rows = results["value_noise"]["grazing_plane"]["rows"]
    assert {r["config"] for r in rows} >= {"trilinear", "ffm M=16", "ffm_exact M=16", "reference"}
    ref = next(r for r in rows if r["config"] == "reference")
    assert ref["rmse"] == 0.0
