"""The benchmarks that compare builds and kernel sets (issue 16): another
revision's build and cache (benchmarks/revisions.py), filter_modes.py
--against with its worker processes, same_bits.py isas and
instruction_counts.py's side-by-side table. Another revision's real build
takes minutes, so here a fake ffmip stands in for it; timings are never
asserted."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ffmip import metrics, synthetic

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
try:
    import filter_modes
    import instruction_counts
    import performance_doc
    import revisions
    import same_bits
finally:
    sys.path.pop(0)

#: A stand-in for another build of ffmip: filter() does no work, logs each
#: call (mode, options, threads, footprints and their sum) to $FAKE_LOG, and
#: isa() reports $FFMIP_ISA as the dispatching builds do.
FAKE_FFMIP = '''
import json, os
__version__ = "fake"
def isa():
    return os.environ.get("FFMIP_ISA", "baseline")
class MipMap:
    def __init__(self, texels):
        self.shape = texels.shape
def filter(mip, quads, mode, threads=0, **options):
    with open(os.environ["FAKE_LOG"], "a") as f:
        f.write(json.dumps([mode, options, threads, len(quads), float(quads.sum())]) + "\\n")
'''


@pytest.fixture
def fake_build(tmp_path):
    """(folder holding the fake ffmip, its call log)."""
    (tmp_path / "fake" / "ffmip").mkdir(parents=True)
    (tmp_path / "fake" / "ffmip" / "__init__.py").write_text(FAKE_FFMIP)
    return tmp_path / "fake", tmp_path / "calls.jsonl"


@pytest.fixture
def repo(tmp_path):
    """A git repository of one commit, and that commit's sha."""
    root = tmp_path / "repo"
    root.mkdir()
    git = lambda *a: subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *a], cwd=root,  # noqa: E731
                                    check=True, capture_output=True, text=True).stdout.strip()
    git("init", "-q")
    (root / "f").write_text("x")
    git("add", "f")
    git("commit", "-q", "-m", "one")
    return root, git("rev-parse", "HEAD")


def test_revisions_resolve_to_full_shas_and_refuse_unknown_names(repo):
    root, sha = repo
    assert revisions.resolve("HEAD", root) == sha and revisions.resolve(sha[:7], root) == sha
    with pytest.raises(ValueError, match="names no commit"):
        revisions.resolve("no-such-branch", root)


def test_an_installed_revision_is_reused_and_a_failed_build_leaves_nothing(repo):
    root, sha = repo
    # A build that fails (the "interpreter" exits 1) raises and leaves no install behind.
    with pytest.raises(RuntimeError, match="failed"):
        revisions.install("HEAD", root, python="false")
    assert not revisions.installed(sha, root)
    assert [p.name for p in revisions.site(sha, root).parent.iterdir()] == []
    assert (root / "build" / "against" / sha / "src" / "f").read_text() == "x"  # git archive of the commit
    # Installed: reused without building (a build here would fail).
    (revisions.site(sha, root) / "ffmip").mkdir(parents=True)
    assert revisions.install(sha[:7], root, python="false") == revisions.site(sha, root)


def test_child_environments_pick_the_build_and_the_isa(monkeypatch, tmp_path):
    monkeypatch.setenv("FFMIP_ISA", "avx512")
    monkeypatch.setenv("PYTHONPATH", "/elsewhere")
    plain = revisions.child_env()
    assert "FFMIP_ISA" not in plain and plain["PYTHONPATH"] == "/elsewhere" and plain["PYTHONHASHSEED"] == "0"
    other = revisions.child_env(tmp_path, isa="avx2")
    assert other["FFMIP_ISA"] == "avx2" and other["PYTHONPATH"].split(":") == [str(tmp_path), "/elsewhere"]


def test_isa_of_reads_the_childs_isa_and_require_isa_refuses_another(fake_build):
    site, _ = fake_build
    env = revisions.child_env(site, isa="avx2")
    assert revisions.isa_of(env) == "avx2"
    revisions.require_isa(env, "avx2")
    revisions.require_isa(env, None)
    with pytest.raises(SystemExit, match="--isa avx512: this build runs avx2"):
        revisions.require_isa({**env, "FFMIP_ISA": "avx2"}, "avx512")


def test_compare_builds_times_every_call_on_both_builds_in_turn(fake_build, tmp_path):
    """The fake build sees the same calls on the same footprints as the real
    one, interleaved with it; the rows carry both builds' medians and the
    ratios the targets read."""
    site, log = fake_build
    textures = {"value_noise": synthetic.value_noise(32)}
    sets = synthetic.standard_sets(32, n=50)
    sets = {"aniso_4": sets["aniso_4"], "big": np.resize(sets["isotropic"], (filter_modes.LARGE_SET, 4, 2))}
    configs = [c for c in filter_modes.CONFIGS if c[0] in ("trilinear", "ffm M=16")]
    envs = {"old": {**revisions.child_env(site), "FAKE_LOG": str(log)}, "new": revisions.child_env(isa=None)}
    folder = tmp_path / "inputs"
    folder.mkdir()
    results, builds = filter_modes.compare_builds(envs, textures, sets, configs, 2, "round-robin", folder)
    assert builds["old"]["version"] == "fake" and builds["old"]["isa"] == "baseline"
    assert builds["new"]["file"] != builds["old"]["file"]

    calls = [json.loads(line) for line in log.read_text().splitlines()]
    threads = {"aniso_4": [1], "big": [1, 2]}
    expected = []
    for name, quads in sets.items():
        expected += [[mode, kw, 1, min(64, len(quads)), pytest.approx(float(quads[:64].sum()))]
                     for _, mode, kw in configs]
        expected += [[mode, kw, t, len(quads), pytest.approx(float(quads.sum()))]
                     for _ in range(2) for _, mode, kw in configs for t in threads[name]]
    assert calls == expected

    for fset in sets:
        rows = results["value_noise"][fset]["rows"]
        assert [r["config"] for r in rows] == ["trilinear", "ffm M=16"]
        for r in rows:
            assert r["revision_speedup"] == pytest.approx(r["ns_1_old"] / r["ns_1"])
            assert len(r["seconds"]["old 1 thread"]) == len(r["seconds"]["new 1 thread"]) == 2
            assert ("two_thread_speedup" in r) == (fset == "big")
        tri = next(r for r in rows if r["config"] == "trilinear")
        assert tri["time_ratio"] == 1.0


def results_of(rows_by_set):
    return {"tex": {fset: {"rows": rows} for fset, rows in rows_by_set.items()}}


def test_the_against_target_table_marks_sets_a_target_skips_and_measures_a_run_lacks():
    row = lambda config, **m: {"config": "", "mode": config["mode"],  # noqa: E731
                               "options": {k: v for k, v in config.items() if k != "mode"}, **m}
    ffm, tri = {"mode": "ffm", "M": 16}, {"mode": "trilinear"}
    targets = [
        metrics.Target(id="a", source="project", text="speed-up", measure="revision_speedup", config=ffm,
                       revision="HEAD", at_least=2.0),
        metrics.Target(id="b", source="project", text="cost", measure="ns_1", config=ffm, against=tri,
                       revision="HEAD", sets=["aniso_4"], at_most=1.5),
        metrics.Target(id="c", source="project", text="threads", measure="two_thread_speedup", config=ffm,
                       revision="HEAD", at_least=1.85),
        metrics.Target(id="d", source="project", text="alone", measure="ns_1", config=ffm, against=tri, at_most=9),
    ]
    results = results_of({
        "aniso_4": [row(ffm, ns_1=3.0, revision_speedup=2.5), row(tri, ns_1=2.5, revision_speedup=1.0)],
        "grazing_plane": [row(ffm, ns_1=3.0, revision_speedup=1.5, two_thread_speedup=1.9),
                          row(tri, ns_1=1.0, revision_speedup=1.0, two_thread_speedup=1.9)],
    })
    table = filter_modes.target_table(results, targets, revision=revisions.resolve("HEAD"))
    lines = {line.split(" | ")[0][2:]: line for line in table.splitlines()[2:]}
    assert set(lines) == {"speed-up", "cost", "threads"}  # "alone" belongs to runs of this build alone
    assert lines["speed-up"].endswith("| 2.500 yes | 1.500 **no** |")
    assert lines["cost"].endswith("| 1.200 yes | - |")
    assert lines["threads"].endswith("| n/a | 1.900 yes |")
    assert "| alone |" in filter_modes.target_table(results, targets)
    assert filter_modes.target_table(results, targets, revision="0" * 40).count("\n") == 1  # names another


def test_every_against_target_names_the_issues_base_and_a_config_it_times():
    """--against times what issue 16's targets name: every mode but nearest
    and supersample, ffm at M=16 and 32."""
    assert [c[0] for c in filter_modes.against_configs()] == [
        "bilinear", "trilinear", "footprint_assembly", "ffm M=16", "ffm M=32", "ffm_adaptive M=16",
        "ffm_exact M=16", "ewa", "reference"]
    against = [t for t in metrics.targets() if t.revision is not None]
    assert against and {t.revision for t in against} == {performance_doc.ISSUE_16_BASE}
    timed = [{"mode": mode, **kw} for _, mode, kw in filter_modes.against_configs()]
    for t in against:
        assert t.benchmark == "filter_modes" and t.config in timed and t.against in (None, *timed), t.id
        assert t.sets is None or set(t.sets) <= set(synthetic.standard_sets(16, n=1)), t.id


def test_filter_modes_refuses_an_isa_the_build_does_not_run():
    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "filter_modes.py"), "--isa", "no-such-isa",
                          "--repeats", "1", "--footprints", "20", "--size", "16", "--plane", "8"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode != 0 and "no-such-isa" in run.stderr, run.stderr[-2000:]


def test_same_bits_isas_compares_every_isa_to_baseline_and_fails_on_a_difference(monkeypatch, tmp_path, capsys):
    """With a fake dispatching build: one save per ISA under its FFMIP_ISA,
    each compared to baseline's; a difference in one exits 1 and names it."""
    import ffmip

    saved = {}

    def fake_save(out, save_args, env):
        saved[env["FFMIP_ISA"]] = save_args
        colors = np.zeros(4, np.float32)
        if env["FFMIP_ISA"] == "avx512":
            colors[1] = np.float32(1e-30)
        np.savez(out, **{"value_noise/4/repeat/aniso_4/ffm M=16/colors": colors})

    monkeypatch.setattr(ffmip, "supported_isas", lambda: ["baseline", "avx2", "avx512"], raising=False)
    monkeypatch.setattr(revisions, "isa_of", lambda env: env["FFMIP_ISA"])
    monkeypatch.setattr(same_bits, "save_in_child", fake_save)
    assert same_bits.main(["isas", "--keep", str(tmp_path), "--size", "8", "--sets", "aniso_4"]) == 1
    assert set(saved) == {"baseline", "avx2", "avx512"}
    assert saved["avx2"] == ["--size", "8", "--footprints", "2000", "--sets", "aniso_4"]
    out = capsys.readouterr().out
    assert "avx2 against baseline: 1 arrays; 0 differ" in out
    assert "avx512 against baseline: 1 arrays; 1 differ" in out and "ffm M=16: 1" in out

    monkeypatch.setattr(revisions, "isa_of", lambda env: "baseline")  # FFMIP_ISA not honoured
    with pytest.raises(RuntimeError, match="FFMIP_ISA=avx2, but ffmip.isa"):
        same_bits.main(["isas", "--keep", str(tmp_path)])


def test_same_bits_isas_on_a_build_without_dispatch_has_nothing_to_compare(monkeypatch, capsys):
    import ffmip

    monkeypatch.delattr(ffmip, "supported_isas", raising=False)
    assert same_bits.main(["isas"]) == 0
    assert "no run-time ISA dispatch" in capsys.readouterr().out


def test_instruction_count_table_puts_builds_side_by_side():
    table = instruction_counts.table({"990891f": {"ffm": 850.0, "ewa": 900.0}, "this build": {"ffm": 425.0,
                                                                                              "ewa": 1000.0}})
    assert table.splitlines()[0] == ("| mode | instructions / pixel, 990891f | instructions / pixel, this build "
                                     "| 990891f / this build |")
    assert table.splitlines()[2:] == ["| ffm | 850 | 425 | 2.00 |", "| ewa | 900 | 1000 | 0.90 |"]
    assert instruction_counts.table({"this build": {"ffm": 425.0}}).splitlines()[2] == "| ffm | 425 |"


def test_the_quick_doc_builds_no_revision(monkeypatch):
    monkeypatch.setattr(revisions, "installed", lambda sha, root=None: False)
    why = performance_doc.missing("build HEAD", quick=True)
    assert "not installed" in why and "--against HEAD" in why
    assert performance_doc.missing("build HEAD", quick=False) is None
    monkeypatch.setattr(revisions, "installed", lambda sha, root=None: True)
    assert performance_doc.missing("build HEAD", quick=True) is None


def test_the_issue_16_section_runs_the_comparison_and_the_counts():
    section = next(s for s in performance_doc.SECTIONS if s.title == "Data-parallel kernels (issue 16)")
    assert section.script == "filter_modes.py" and section.args[:2] == ("--against", performance_doc.ISSUE_16_BASE)
    assert [(p.script, p.args) for p in section.parts] == [
        ("instruction_counts.py", ("--against", performance_doc.ISSUE_16_BASE)),
        ("same_bits.py", ("isas", "--against", performance_doc.ISSUE_16_BITS))]
    blender = next(s for s in performance_doc.SECTIONS if s.script == "footprints_blender.py")
    assert [(p.script, p.args[:2]) for p in blender.parts] == [
        ("footprints_blender.py", ("--against", performance_doc.ISSUE_16_BASE))]


def test_the_worker_protocol(tmp_path):
    """filter_worker.py: a line describing the build, then a line of seconds per request."""
    np.save(tmp_path / "texture-t.npy", synthetic.value_noise(16))
    np.save(tmp_path / "set-s.npy", synthetic.standard_sets(16, n=10)["aniso_4"])
    with filter_modes.Worker(revisions.child_env(), tmp_path) as w:
        assert w.build["version"] and w.build["file"].endswith("__init__.py")
        assert w.seconds(texture="t", set="s", mode="ffm", options={"M": 16}, threads=1, pixels=3) > 0
    assert w.proc.returncode == 0


def test_same_bits_isas_against_a_revision_compares_every_isa_to_that_build(monkeypatch, tmp_path, capsys):
    import ffmip

    monkeypatch.setattr(ffmip, "supported_isas", lambda: ["baseline", "avx2"], raising=False)
    monkeypatch.setattr(revisions, "isa_of", lambda env: env["FFMIP_ISA"])
    monkeypatch.setattr(revisions, "install", lambda rev: tmp_path / "old-site")
    saved = []

    def fake_save(out, save_args, env):
        saved.append(env.get("FFMIP_ISA") or env["PYTHONPATH"].split(":")[0])
        np.savez(out, **{"t/4/repeat/s/ewa/colors": np.zeros(2, np.float32)})

    monkeypatch.setattr(same_bits, "save_in_child", fake_save)
    assert same_bits.main(["isas", "--against", "HEAD", "--keep", str(tmp_path)]) == 0
    assert saved == ["baseline", "avx2", str(tmp_path / "old-site")]
    head = revisions.resolve("HEAD")[:9]
    out = capsys.readouterr().out
    assert f"baseline against {head} (--against HEAD): 1 arrays; 0 differ" in out
    assert f"avx2 against {head} (--against HEAD): 1 arrays; 0 differ" in out
