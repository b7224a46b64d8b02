"""The bake's output folder (ffmip.bake): refused before any work when it
cannot be written, what an earlier bake left there, and the clean-up that
removes only ffmip's own files."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from ffmip import bake


def test_unusable_output_folders_are_refused_before_anything_is_written(tmp_path):
    (tmp_path / "file").write_bytes(b"")
    (tmp_path / "out" / "ffm").parent.mkdir()
    (tmp_path / "out" / "ffm").write_bytes(b"")
    cases = {"": "the output folder is empty",
             " ": "the output folder is empty",
             tmp_path / "file": "is an existing file",
             tmp_path / "file" / "a" / "b": "lies under the file",
             tmp_path / "out": "where mode ffm's files go, is a file"}
    for out, message in cases.items():
        with pytest.raises(bake.BakeError, match=message):
            bake.check_output_folder(out, ["trilinear", "ffm"])
    assert bake.check_output_folder(tmp_path / "new" / "deeper", ["ffm"]) == tmp_path / "new" / "deeper"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "out"]  # nothing created, no probe left


def test_a_folder_this_process_cannot_write_is_refused(tmp_path):
    read_only = tmp_path / "ro"
    read_only.mkdir()
    read_only.chmod(0o555)
    try:
        # root writes into any folder whatever its mode bits; /proc refuses new files to everyone.
        target = read_only if os.geteuid() != 0 else Path("/proc")
        with pytest.raises(bake.BakeError, match=f"cannot write into '{target}'"):
            bake.check_output_folder(target / "bake", ["ffm"])
    finally:
        read_only.chmod(0o755)


def _earlier(out, mode, frames, *, files=None, **header):
    folder = out / mode
    folder.mkdir(parents=True)
    for f in frames if files is None else files:
        for suffix in bake.FRAME_SUFFIXES:
            (folder / bake.frame_name(f)).with_suffix(suffix).write_bytes(b"x")
    doc = dict(header, ffmip="0", mode=mode, options={"mode": mode, "M": 16, "threads": 0},
               frames=[{"frame": f} for f in frames])
    (folder / bake.STATS_NAME).write_text(json.dumps(doc))


def test_earlier_bake_lists_the_finished_frames(tmp_path):
    _earlier(tmp_path, "ffm", [1, 2, 3], files=[1, 3, 4], wrap="repeat")
    (tmp_path / "ffm" / "frame_0003.png").unlink()
    e = bake.earlier_bake(tmp_path, "ffm")
    assert sorted(e.finished) == [1]  # 2 has no files, 3 lacks its PNG, 4 is not listed
    assert [p.name for p in e.frame_files] == ["frame_0001.exr", "frame_0001.png", "frame_0003.exr",
                                               "frame_0004.exr", "frame_0004.png"]
    assert bake.earlier_bake(tmp_path, "trilinear").stats is None
    header = {"wrap": "clamp", "options": {"mode": "ffm", "M": 32, "threads": 4}}
    assert bake.header_differences(e.stats, header) == ["wrap: 'repeat' -> 'clamp'", "M: 16 -> 32"]


def test_files_ffmip_did_not_write_are_refused(tmp_path):
    (tmp_path / "ffm").mkdir()
    (tmp_path / "ffm" / "frame_0001.png").write_bytes(b"someone's render")
    with pytest.raises(bake.BakeError, match="holds frame_0001.png that ffmip did not write"):
        bake.earlier_bake(tmp_path, "ffm")
    (tmp_path / "ffm" / "stats.json").write_text('{"frames": []}')
    with pytest.raises(bake.BakeError, match="is not an ffmip bake's stats.json"):
        bake.earlier_bake(tmp_path, "ffm")


def test_clean_removes_only_what_ffmip_wrote(tmp_path):
    _earlier(tmp_path, "ffm", [1, 2])
    _earlier(tmp_path, "trilinear", [1])
    (tmp_path / "ffm" / ".frame_0003.exr.0123abcd.tmp").write_bytes(b"")  # left by a killed bake
    keep = [tmp_path / "ffm" / "notes.txt", tmp_path / "ffm" / "frame_0001.jpg", tmp_path / "summary.txt",
            tmp_path / "mine" / "frame_0001.exr", tmp_path / "mine" / "stats.json"]
    for p in keep:
        p.parent.mkdir(exist_ok=True)
        p.write_bytes(b"not ffmip's")
    removed = bake.clean_output(tmp_path)
    assert len(removed) == 5 + 1 + 3
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file()) == sorted(
        str(p.relative_to(tmp_path)) for p in keep)
    assert (tmp_path / "trilinear").is_dir()


def test_describe_frames():
    assert bake.describe_frames([7, 1, 2, 3, 9, 10]) == "1-3, 7, 9-10"
    assert bake.frame_of_file("frame_0042.exr") == 42 and bake.frame_of_file("frame_-001.png") == -1
    assert bake.frame_of_file("frame_0042.jpg") is None
