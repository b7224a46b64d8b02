"""The bake's command line under faults, in a child process as a user runs
it: Ctrl-C (SIGINT) in a long bake, and a disk that fills up (a file size
limit: a write past it fails with EFBIG, as a full disk fails with ENOSPC).
Each ends with one line, no traceback, no temporary, every finished frame
kept with its stats.json, and the same command resumes the bake."""

from __future__ import annotations

import json
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import require
from helpers import default_sigint

bpy = require("bpy")


def _blend(scenes, path: Path, size: int) -> Path:
    scenes.checkerboard(size=size, texture=32, squares=4)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def _command(blend, out, frames, modes="trilinear"):
    return [sys.executable, "-m", "ffmip", "bake", str(blend), "--image", "checkerboard", "--modes", modes,
            "--frames", frames, "--out", str(out), "--no-timing", "--quiet"]


def _listed(out, mode):
    return [f["frame"] for f in json.loads((out / mode / "stats.json").read_text())["frames"]]


def _tree(root: Path) -> dict:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _assert_clean_stop(run_stderr: str, out: Path, mode: str):
    assert "Traceback" not in run_stderr, run_stderr
    assert not [p for p in out.rglob(".*")], "a temporary was left behind"
    for frame in _listed(out, mode):  # every frame stats.json lists is whole
        for suffix in (".exr", ".png"):
            assert (out / mode / f"frame_{frame:04d}{suffix}").stat().st_size > 0


def test_ctrl_c_keeps_finished_frames_and_the_same_command_resumes(scenes, tmp_path):
    blend = _blend(scenes, tmp_path / "board.blend", 32)
    out = tmp_path / "out"
    cmd = _command(blend, out, "1-40", "nearest,trilinear")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    stats = out / "trilinear" / "stats.json"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            if len(_listed(out, "trilinear")) >= 2:
                break
        except (OSError, ValueError):  # not there yet
            pass
        time.sleep(0.02)
    assert proc.poll() is None, "the bake ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    _assert_clean_stop(stderr, out, "trilinear")
    done = _listed(out, "trilinear")
    assert 2 <= len(done) < 40 and done == list(range(1, len(done) + 1))
    lines = [l for l in stderr.splitlines() if l.strip() and "Read blend" not in l]
    assert len(lines) == 1 and lines[0].startswith("ffmip: interrupted: "), stderr
    assert "run the same command again" in lines[0]
    kept = {p: p.stat().st_mtime_ns for p in (out / "trilinear").glob("frame_000[12].*")}
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert "kept frames 1-" in rerun.stdout
    assert {p: p.stat().st_mtime_ns for p in kept} == kept  # resumed, not redone
    assert _listed(out, "trilinear") == _listed(out, "nearest") == list(range(1, 41))
    assert stats.is_file() and len(list((out / "nearest").glob("frame_*"))) == 80


def test_a_full_disk_stops_with_the_file_and_keeps_finished_frames(scenes, tmp_path):
    blend = _blend(scenes, tmp_path / "board.blend", 8)
    whole = tmp_path / "whole"
    run = subprocess.run(_command(blend, whole, "1-4"), capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    doc = json.loads((whole / "trilinear" / "stats.json").read_text())

    def stats_size(k):
        return len(json.dumps(dict(doc, frames=doc["frames"][:k]), indent=2, sort_keys=True)) + 1

    # A limit that frame files and stats.json of two frames fit, stats.json of three frames not.
    limit = (stats_size(2) + stats_size(3)) // 2
    assert max(p.stat().st_size for p in whole.rglob("frame_*")) < limit

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    out = tmp_path / "out"
    run = subprocess.run(_command(blend, out, "1-4"), capture_output=True, text=True, timeout=300, preexec_fn=limited)
    assert run.returncode == 2, run.stderr
    lines = [l for l in run.stderr.splitlines() if l.strip()]
    assert lines == [f"ffmip: error: cannot write '{out / 'trilinear' / 'stats.json'}': File too large"], run.stderr
    _assert_clean_stop(run.stderr, out, "trilinear")
    assert _listed(out, "trilinear") == [1, 2]
    # With room again, the same command finishes the bake: the same bytes as one that never stopped.
    rerun = subprocess.run(_command(blend, out, "1-4"), capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert "kept frames 1-2" in rerun.stdout
    assert _tree(out) == _tree(whole)
