"""The bake's command line as a newcomer meets it: every mistake (a file that
is no .blend, an output folder it cannot use, a camera among the targets, a
flag without the one it qualifies) is one line in the command line's words
and exit status 2, before any frame; what it cannot see is a warning; an
output folder with an earlier bake is resumed, refused or cleaned."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from conftest import require

bpy = require("bpy")

import ffmip
from ffmip import io
from ffmip.__main__ import main
from ffmip.blender import cli, images


def _blend(scenes, tmp_path, name="board.blend", *, away=False):
    scenes.checkerboard(size=24, texture=32, squares=4)
    if away:  # looking up, at the sky: the camera sees no target
        bpy.data.objects["Camera"].rotation_euler = (math.radians(170), 0, 0)
    path = tmp_path / name
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def _bake(*args, quiet=True):
    return main(["bake", *map(str, args), *(["--quiet"] if quiet else [])])


def _error(capsys) -> str:
    """The one line a refused command wrote on stderr."""
    err = capsys.readouterr().err
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("ffmip: error: "), err
    return lines[0]


def _files(root: Path) -> dict:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in sorted(root.rglob("*")) if p.is_file()}


def test_a_file_that_is_no_blend_is_one_line(scenes, tmp_path, capsys):
    good = _blend(scenes, tmp_path).read_bytes()
    cases = {"text.blend": (b"hello, I am text\n", "it does not begin as one"), "empty.blend": (b"", "it is empty"),
             "truncated.blend": (good[: len(good) // 2], "truncated or damaged")}
    for name, (data, why) in cases.items():
        (tmp_path / name).write_bytes(data)
        assert _bake(tmp_path / name, "--image", "checkerboard", "--out", tmp_path / "out") == 2
        line = _error(capsys)
        assert str(tmp_path / name) in line and why in line, line
    assert not (tmp_path / "out").exists()


def test_unusable_output_folders_are_refused_before_the_first_frame(scenes, tmp_path, capsys):
    blend = _blend(scenes, tmp_path)
    (tmp_path / "file").write_bytes(b"x")
    (tmp_path / "bad" / "ffm").mkdir(parents=True)
    (tmp_path / "bad" / "trilinear").write_bytes(b"x")
    cases = {"": "the output folder is empty", tmp_path / "file": "is an existing file",
             tmp_path / "file" / "sub": "lies under the file",
             tmp_path / "bad": "where mode trilinear's files go, is a file",
             Path("/proc/ffmip"): "cannot write into '/proc'"}
    for out, message in cases.items():
        assert _bake(blend, "--image", "checkerboard", "--modes", "ffm,trilinear", "--out", out) == 2
        assert message in _error(capsys)
    assert not list((tmp_path / "bad" / "ffm").iterdir())


def test_targets_must_be_meshes_and_an_empty_view_is_a_warning(scenes, tmp_path, capsys):
    blend = _blend(scenes, tmp_path)
    assert _bake(blend, "--image", "checkerboard", "--objects", "Camera", "--out", tmp_path / "a") == 2
    line = _error(capsys)
    assert "--objects: 'Camera' is a camera object, not a mesh" in line
    assert not (tmp_path / "a").exists()
    away = _blend(scenes, tmp_path, "away.blend", away=True)
    assert _bake(away, "--image", "checkerboard", "--modes", "trilinear", "--frames", "1-3",
                 "--out", tmp_path / "b") == 0
    warnings = [l for l in capsys.readouterr().err.splitlines() if l.startswith("ffmip: warning:")]
    assert warnings == ["ffmip: warning: frame 1: camera 'Camera' sees none of the target objects (ground); "
                        "its images are empty"]


def test_command_line_messages_name_flags_not_arguments(scenes, tmp_path, capsys):
    blend = _blend(scenes, tmp_path)
    assert _bake(blend, "--image", "checkerboard", "--camera", "Nope", "--out", tmp_path / "a") == 2
    line = _error(capsys)
    assert "for --camera" in line and "camera=" not in line
    assert _bake(blend, "--image", "checkerboard", "--objects", "Nope", "--out", tmp_path / "a") == 2
    assert "--objects: no object 'Nope'" in _error(capsys)
    assert cli.command_line_wording("objects is empty; pass camera= or image_file= (clean=True)") == (
        "--objects is empty; pass --camera or --image-file (--clean)")


def test_image_file_needs_a_blend_and_colorspace_needs_an_image_file(scenes, tmp_path, capsys):
    blend = _blend(scenes, tmp_path)
    png = io.write_png(tmp_path / "t.png", np.random.default_rng(1).uniform(0, 1, (8, 8, 4)).astype(np.float32))
    assert _bake("--image-file", png, "--objects", "ground", "--out", tmp_path / "a") == 2
    assert "give the .blend file to bake" in _error(capsys)
    assert _bake(blend, "--image", "checkerboard", "--colorspace", "srgb", "--out", tmp_path / "a") == 2
    assert "--colorspace is the colour space of --image-file" in _error(capsys)
    assert not (tmp_path / "a").exists()
    assert _bake(blend, "--image-file", png, "--objects", "ground", "--modes", "bilinear", "--out", tmp_path / "a") == 0
    st = json.loads((tmp_path / "a" / "bilinear" / "stats.json").read_text())
    assert st["texture"]["colorspace"] == images.blender_colour_config().resolve("sRGB") != "auto"


def test_a_rerun_resumes_another_bake_is_refused_and_clean_removes_only_ffmips_files(scenes, tmp_path, capsys):
    blend = _blend(scenes, tmp_path)
    out = tmp_path / "out"
    args = [blend, "--image", "checkerboard", "--modes", "ffm,trilinear", "--out", out, "--no-timing"]
    assert _bake(*args, "--frames", "1-2") == 0
    first = _files(out)
    capsys.readouterr()
    # The same bake again keeps every finished frame; a longer range bakes only the new frame.
    assert _bake(*args, "--frames", "1-2") == 0
    assert "kept frames 1-2 of the earlier run" in capsys.readouterr().out
    assert _files(out) == first
    assert _bake(*args, "--frames", "1-3") == 0
    now = _files(out)
    assert {k: v for k, v in now.items() if "frame_0003" not in k and "stats" not in k} == {
        k: v for k, v in first.items() if "stats" not in k}
    assert [f["frame"] for f in json.loads((out / "ffm" / "stats.json").read_text())["frames"]] == [1, 2, 3]
    # Other options: refused, saying what differs and offering --clean.
    assert _bake(*args, "--frames", "1", "--M", "32") == 2
    line = _error(capsys)
    assert "holds frames 1-3 of another bake (M: 16 -> 32)" in line and "(--clean)" in line
    assert _files(out) == now
    # --clean removes ffmip's files only.
    (out / "ffm" / "notes.txt").write_text("mine")
    assert _bake(*args, "--frames", "1", "--M", "32", "--clean") == 0
    assert sorted(_files(out)) == sorted([f"{m}/{n}" for m in ("ffm", "trilinear")
                                          for n in ("frame_0001.exr", "frame_0001.png", "stats.json")] + ["ffm/notes.txt"])
    assert json.loads((out / "ffm" / "stats.json").read_text())["options"]["M"] == 32


def test_files_ffmip_did_not_write_are_never_overwritten(scenes, tmp_path, capsys):
    blend = _blend(scenes, tmp_path)
    mine = tmp_path / "out" / "ffm" / "frame_0001.png"
    mine.parent.mkdir(parents=True)
    mine.write_bytes(b"my own render")
    for extra in ([], ["--clean"]):
        assert _bake(blend, "--image", "checkerboard", "--modes", "ffm", "--out", tmp_path / "out", *extra) == 2
        assert "frame_0001.png that ffmip did not write" in _error(capsys)
    assert mine.read_bytes() == b"my own render" and sorted(os.listdir(mine.parent)) == ["frame_0001.png"]


def test_help_says_what_ffmip_does_and_shows_defaults(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "72")
    with pytest.raises(SystemExit):
        main(["--help"])
    top = capsys.readouterr().out
    assert "ffmip filters textures" in top and "python -m ffmip demo" in top and "``" not in top
    with pytest.raises(SystemExit):
        main(["bake", "--help"])
    text = capsys.readouterr().out
    words = set(text.replace(",", " ").split())
    assert set(ffmip.MODES) <= words  # no mode name broken across lines
    flat = " ".join(text.split())
    for flag, default in (("--snapping", "Default: 'midpoint'"), ("--threads", "Default: 0."),
                          ("--out", "default: ./ffmip-bake")):
        assert default in flat[flat.rindex(flag + " "):][:600], flag  # the listing, after the usage
    assert "resumed" in flat and "--clean" in flat


@pytest.mark.parametrize("argv, message", [
    (["--size", "0"], "argument --size: must be in 1..4096, got 0"),
    (["--size", "-5"], "argument --size: must be in 1..4096, got -5"),
    (["--checker-size", "0"], "argument --checker-size: must be in 16..8192, got 0"),
    (["--checker-size", "big"], "argument --checker-size: must be a whole number in 16..8192, got 'big'"),
    (["--texture", "64"], "unrecognized arguments: --texture 64"),
])
def test_demo_refuses_sizes_out_of_range(argv, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as e:
        main(["demo", "--out", str(tmp_path), *argv])
    assert e.value.code == 2 and message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
