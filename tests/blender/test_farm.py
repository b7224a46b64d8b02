"""The farm job (ffmip.farm): the Open Job Description bundle validates, runs
locally task by task through openjd, and merges into the bytes a
single-machine bake writes; a killed task re-runs to the same files."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from conftest import require

bpy = require("bpy")
require("openjd.cli")

from ffmip import farm

MODES = "trilinear,ffm"
# Generated filter flags too (a value, a --no- form): the tasks must get them all.
BAKE_ARGS = ["--image", "checkerboard", "--modes", MODES, "--no-timing", "--quiet", "--no-two-windows",
             "--isotropy-limit", "4.0"]


def _files(root, skip=(farm.CHUNKS_DIR, "farm-job")):
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.relative_to(root).parts[0] not in skip}


def _ffmip(*args, **kw):
    return subprocess.run([sys.executable, "-m", "ffmip", *args], capture_output=True, text=True, **kw)


def _openjd(*args, **kw):
    return subprocess.run([sys.executable, "-m", "openjd", *args], capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def animation(tmp_path_factory):
    from ffmip.blender import scenes

    root = tmp_path_factory.mktemp("farm")
    scenes.camera_animation(size=24, texture=64, frames=4)
    blend = root / "animation.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    single = _ffmip("bake", str(blend), "--frames", "1-4", "--out", str(root / "single"), *BAKE_ARGS)
    assert single.returncode == 0, single.stderr
    return root, blend


def _bundle(root, blend, out):
    r = _ffmip("farm", str(blend), "--frames", "1-4", "--chunk", "2", "--out", str(out), *BAKE_ARGS)
    assert r.returncode == 0, r.stderr
    return out / "farm-job" / "template.json"


def _params(template):
    """openjd's job parameters for the bundle: its parameter_values.json and this Python."""
    values = json.loads((template.parent / "parameter_values.json").read_text())["parameterValues"]
    return [arg for v in values for arg in ("-p", f"{v['name']}={v['value']}")] + ["-p", f"Executable={sys.executable}"]


def _bake_task(template, frames):
    """The command line that runs one Bake task of the job through openjd."""
    return [sys.executable, "-m", "openjd", "run", str(template), "--step", "Bake", "--task-param", f"Frames={frames}",
            *_params(template)]


def test_bundle_validates_runs_and_merges_to_the_single_bake(animation):
    root, blend = animation
    out = root / "farmed"
    template = _bundle(root, blend, out)
    doc = json.loads(template.read_text())
    assert doc["specificationVersion"] == "jobtemplate-2023-09"
    assert doc["steps"][0]["parameterSpace"]["taskParameterDefinitions"][0]["range"] == ["1-2", "3-4"]
    script = doc["steps"][0]["script"]["embeddedFiles"][0]["data"]
    for arg in ("--image checkerboard", "--modes trilinear,ffm", "--no-timing", "--quiet", "--no-two-windows",
                "--isotropy-limit 4.0"):
        assert arg in script
    check = _openjd("check", str(template))
    assert check.returncode == 0, check.stdout + check.stderr

    for step in ("Bake", "Merge"):
        r = _openjd("run", str(template), "--step", step, *_params(template))
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    single, farmed = _files(root / "single"), _files(out)
    assert sorted(farmed) == sorted(single)
    assert len(single) == 2 * (4 * 2 + 1)  # two modes: four frames of EXR + PNG, and stats.json
    assert farmed == single


def test_a_killed_task_reruns_to_the_same_files(animation):
    root, blend = animation
    out = root / "killed"
    template = _bundle(root, blend, out)
    chunk = out / farm.CHUNKS_DIR / "3-4"
    task = subprocess.Popen(_bake_task(template, "3-4"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not any(chunk.rglob("*.exr")):
        time.sleep(0.05)
    os.killpg(task.pid, signal.SIGKILL)  # mid-bake: some of the chunk's files written, not all
    task.wait()
    written_before_kill = sorted(p.name for p in chunk.rglob("*") if p.is_file())
    assert written_before_kill, "the task was killed before it wrote anything"

    for frames in ("1-2", "3-4"):
        r = subprocess.run(_bake_task(template, frames), capture_output=True, text=True)
        assert r.returncode == 0, r.stdout[-3000:]
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]  # no partial file left
    merged = farm.merge_chunks(out, ["1-2", "3-4"])
    assert merged and _files(out) == _files(root / "single")


def test_merge_refuses_missing_or_mismatched_chunks(animation, tmp_path):
    root, blend = animation
    out = tmp_path / "partial"
    template = _bundle(root, blend, out)
    r = subprocess.run(_bake_task(template, "1-2"), capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-3000:]
    with pytest.raises(farm.FarmError, match="chunk 3-4: missing"):
        farm.merge_chunks(out, ["1-2", "3-4"])
    shutil.copytree(out / farm.CHUNKS_DIR / "1-2", out / farm.CHUNKS_DIR / "1-3")
    with pytest.raises(farm.FarmError, match=r"chunk 1-3, mode (ffm|trilinear): frames \[1, 2\], expected \[1, 2, 3\]"):
        farm.merge_chunks(out, ["1-3"])
    # A chunk 3-4 whose ffm was baked with another M.
    for mode in ("ffm", "trilinear"):
        d = json.loads((out / farm.CHUNKS_DIR / "1-2" / mode / "stats.json").read_text())
        for f in d["frames"]:
            f["frame"] += 2
        if mode == "ffm":
            d["options"]["M"] = 32
        (out / farm.CHUNKS_DIR / "3-4" / mode).mkdir(parents=True, exist_ok=True)
        (out / farm.CHUNKS_DIR / "3-4" / mode / "stats.json").write_text(json.dumps(d))
    with pytest.raises(farm.FarmError, match="chunk 3-4, mode ffm: baked with other options"):
        farm.merge_chunks(out, ["1-2", "3-4"])


@pytest.mark.parametrize("frames, chunk, want", [
    ("1-5", 2, ["1-2", "3-4", "5-5"]),
    ("1-9:2", 2, ["1-3:2", "5-7:2", "9-9:2"]),
    ("7", 24, ["7-7"]),
])
def test_chunks_cover_the_frames_once(frames, chunk, want):
    specs = farm.chunk_specs(farm.parse_frame_range(frames), chunk)
    assert specs == want
    assert sum((farm.parse_frame_range(s) for s in specs), []) == farm.parse_frame_range(frames)


@pytest.mark.parametrize("frames, chunk, message", [("5-1", 2, "A <= B"), ("x", 2, "must be N"), ("1-4", 0, "at least 1")])
def test_bad_frames_or_chunks_are_refused(frames, chunk, message):
    with pytest.raises(farm.FarmError, match=message):
        farm.chunk_specs(farm.parse_frame_range(frames), chunk)
