"""The Bake operator meets the command line's checks as Blender reports: an
output folder it cannot use or holding files ffmip did not write is an
ERROR report (never a traceback, never an overwritten file), an empty view
or an earlier bake's frames left beside the new ones a WARNING."""

import math
from types import SimpleNamespace

import pytest
from conftest import require

bpy = require("bpy")

from ffmip.ui.operators.bake import FFMIP_OT_bake  # noqa: E402


def _execute(context):
    """FFMIP_OT_bake.execute with an operator that keeps its reports."""
    op = SimpleNamespace(reports=[])
    op.report = lambda kind, message: op.reports.append((next(iter(kind)), message))
    return FFMIP_OT_bake.execute(op, context), op.reports


def test_an_unusable_output_folder_is_an_error_report(board, tmp_path):
    (tmp_path / "file").write_bytes(b"x")
    board.ffmip.output_dir = str(tmp_path / "file")
    with pytest.raises(RuntimeError, match="is an existing file") as e:
        bpy.ops.ffmip.bake()
    assert "Traceback" not in str(e.value)
    assert _execute(bpy.context) == ({"CANCELLED"}, [("ERROR", f"the output folder '{tmp_path / 'file'}' is an "
                                                               "existing file")])


def test_files_ffmip_did_not_write_are_not_overwritten(board, tmp_path):
    mine = tmp_path / "out" / "ffm" / "frame_0001.exr"
    mine.parent.mkdir(parents=True)
    mine.write_bytes(b"my render")
    result, reports = _execute(bpy.context)
    assert result == {"CANCELLED"} and reports[0][0] == "ERROR" and "that ffmip did not write" in reports[0][1]
    assert mine.read_bytes() == b"my render" and not (tmp_path / "out" / "trilinear").exists()


def test_an_empty_view_and_frames_left_behind_are_warnings(board, tmp_path):
    s = board.ffmip
    s.use_frame_range, s.frame_start, s.frame_end = True, 1, 3
    assert _execute(bpy.context) == ({"FINISHED"}, [("INFO", f"ffmip: wrote 14 files for 2 modes, 3 of 3 frames "
                                                              f"complete (1, 2, 3), in {tmp_path / 'out'}")])
    s.frame_end = 1
    board.camera.rotation_euler = (math.radians(170), 0, 0)  # at the sky
    result, reports = _execute(bpy.context)
    assert result == {"FINISHED"}
    assert [r for r in reports if r[0] == "WARNING"] == [
        ("WARNING", f"ffmip: '{tmp_path / 'out' / 'trilinear'}' keeps frames 2-3 of an earlier bake, which its new "
                    "stats.json will not list"),
        ("WARNING", f"ffmip: '{tmp_path / 'out' / 'ffm'}' keeps frames 2-3 of an earlier bake, which its new "
                    "stats.json will not list"),
        ("WARNING", "ffmip: frame 1: camera 'Camera' sees none of the target objects (ground); its images are empty"),
    ]
