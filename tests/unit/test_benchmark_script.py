"""The speed/error benchmark still runs end to end (tiny sizes; what it
measures is not asserted here: timings are never tests)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ffmip import metrics
from helpers import run_benchmark

ROOT = Path(__file__).resolve().parents[2]


def test_filter_modes_benchmark_runs_and_reports_every_target(tmp_path):
    out = tmp_path / "bench.json"
    run = run_benchmark("filter_modes.py", "--repeats", "1", "--footprints", "200", "--size", "64", "--plane",
                        "48", "--json", str(out))
    results = json.loads(out.read_text())
    assert set(results) == {"checkerboard", "value_noise"}
    rows = results["value_noise"]["grazing_plane"]["rows"]
    assert {r["config"] for r in rows} >= {"trilinear", "ffm M=16", "ffm_exact M=16", "reference"}
    ref = next(r for r in rows if r["config"] == "reference")
    assert ref["rmse"] == 0.0
    claims = run.stdout.split("### Claims and targets")[1].split("\n### ")[0]
    for t in metrics.targets():
        if t.benchmark == "filter_modes" and t.revision is None and (os.cpu_count() or 1) >= t.min_cpus:
            line = next(line for line in claims.splitlines() if line.startswith(f"| {t.text} |"))
            assert line.count(" yes") + line.count(" **no**") == 8, line


def test_every_target_names_a_benchmark_config():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import filter_modes
    finally:
        sys.path.pop(0)
    configs = [{"mode": mode, **kw} for _, mode, kw in filter_modes.CONFIGS]
    for t in metrics.targets():
        if t.benchmark == "filter_modes":
            for spec in (t.config, t.against):
                assert spec is None or spec in configs, (t.id, spec)


def test_performance_doc_quick_run_writes_every_section(tmp_path):
    """./run perfdoc --quick: the generator runs the benchmarks on tiny inputs
    and writes the doc's header and one section per benchmark."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import performance_doc
    finally:
        sys.path.pop(0)
    out = tmp_path / "performance.md"
    run_benchmark("performance_doc.py", "--quick", "--out", str(out))
    text = out.read_text()
    assert text.startswith("# Performance\n")
    assert "./run perfdoc --quick" in text and "- commit: `" in text and "- machine: " in text
    sections = re.findall(r"^## (.+)$", text, re.M)
    assert sections == [s.title for s in performance_doc.SECTIONS]
    body = dict(zip(sections, re.split(r"^## .+$", text, flags=re.M)[1:]))
    # issue 16's comparison: run where the other build is installed, its instruction counts not with --quick
    issue_16 = body["Data-parallel kernels (issue 16)"]
    assert re.search(r"^### Instructions per pixel, before and after\n(.*\n)*Not run with `--quick`", issue_16, re.M)
    assert "`python benchmarks/filter_modes.py --against 990891f --repeats 2" in issue_16 or "Not run:" in issue_16
    # the report's run, its summary and targets below the section's heading, its links beside the doc
    report = body["Accuracy and speed of every mode"]
    if "Not run:" not in report:
        assert re.search(r"^### Summary$", report, re.M) and re.search(r"^### Targets and the paper", report, re.M)
        assert "(report/index.md)" in report and (tmp_path / "report" / "index.md").is_file()
        for link in re.findall(r"\]\((report/[^)]+)\)", report):
            assert (tmp_path / link).is_file(), link
    for title in ("Two threads against one", "MIP levels on huge pages", "Texel prefetches"):
        assert "| mode |" in body[title] or "Not run:" in body[title], body[title]
    threads = body["Two threads against one"]
    if "Not run:" not in threads:
        # every row of the first table has the two-process ceiling, a ratio
        rows = re.findall(r"^\| (?:trilinear|ffm|ffm_exact) \| (?:isotropic|aniso_4|aniso_16|grazing_plane) \|.*$",
                          threads, re.M)
        assert len(rows) == 12 and all(re.search(r"\| \d+\.\d\dx \|$", r) for r in rows), threads
    farm = body["Farm chunks"]
    assert ("| one job |" in farm and "Overhead per chunk" in farm) or "Not run:" in farm, farm


def test_both_timing_orders_time_every_config_on_one_and_all_threads(monkeypatch):
    """--order round-robin and per-mode run the same calls, only in another
    order: each config gets a median on one thread and on all threads."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import filter_modes
    finally:
        sys.path.pop(0)
    import ffmip
    from ffmip import synthetic

    calls = []
    real_filter = ffmip.filter

    def counting_filter(mip, quads, mode, **kw):
        calls.append((mode, kw.get("threads")))
        return real_filter(mip, quads, mode, **kw)

    monkeypatch.setattr(ffmip, "filter", counting_filter)
    mip = ffmip.MipMap(synthetic.value_noise(32))
    quads = synthetic.standard_sets(32, n=20)["aniso_4"]
    orders = {}
    for order in ("round-robin", "per-mode"):
        calls.clear()
        times = filter_modes.timings(mip, quads, 2, order)
        assert set(times) == {(label, t) for label, _, _ in filter_modes.CONFIGS for t in (1, 0)}
        assert all(v > 0 for v in times.values())
        orders[order] = list(calls)
    assert sorted(orders["round-robin"], key=repr) == sorted(orders["per-mode"], key=repr)
    assert orders["round-robin"] != orders["per-mode"]
    n = len(filter_modes.CONFIGS)
    assert [m for m, _ in orders["per-mode"][:4]] == [filter_modes.CONFIGS[0][1]] * 4
    assert len(orders["per-mode"]) == 4 * n


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="huge pages are requested on Linux only")
def test_huge_pages_benchmark_runs():
    run = run_benchmark("huge_pages.py", "--size", "512", "--footprints", "100", "--repeats", "1", "--rounds", "1")
    rows = [line for line in run.stdout.splitlines() if line.startswith("| ffm") or line.startswith("| trilinear")]
    assert len(rows) == 9, run.stdout


def test_same_bits_finds_no_difference_between_two_runs_and_names_a_changed_config(tmp_path):
    """same_bits.py save is deterministic (two runs compare equal, exit 0),
    and compare reports a changed array under its config and exits 1."""
    script = str(ROOT / "benchmarks" / "same_bits.py")
    files = [tmp_path / "a.npz", tmp_path / "b.npz"]
    for f in files:
        run = subprocess.run([sys.executable, script, "save", str(f), "--size", "16", "--footprints", "40",
                              "--sets", "isotropic,aniso_16"], capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr[-2000:]
    same = subprocess.run([sys.executable, script, "compare", *map(str, files)], capture_output=True, text=True)
    assert same.returncode == 0 and " 0 differ" in same.stdout, same.stdout

    with np.load(files[1]) as f:
        arrays = {k: f[k] for k in f.files}
    key = next(k for k in arrays if "/ffm snapping=integer/" in k and k.endswith("/colors"))
    arrays[key] = arrays[key].copy()
    arrays[key].flat[0] = np.nextafter(arrays[key].flat[0], np.float32(2))  # one bit
    np.savez(files[1], **arrays)
    changed = subprocess.run([sys.executable, script, "compare", *map(str, files)], capture_output=True, text=True)
    assert changed.returncode == 1
    assert " 1 differ" in changed.stdout and "ffm snapping=integer: 1" in changed.stdout, changed.stdout
