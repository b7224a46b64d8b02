"""ffmip.Error is the base of every error bad input causes; the command lines
turn one into a single line and exit status 2, and let a bug's traceback show."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import ffmip
from ffmip import errors
from ffmip.blender import cli

BLOCK_BPY = "import sys; sys.modules['bpy'] = None\n"


def test_hierarchy():
    for cls, builtin in ((ffmip.OptionTypeError, TypeError), (ffmip.OptionValueError, ValueError),
                         (ffmip.BakeError, ValueError), (ffmip.FootprintError, ValueError),
                         (ffmip.CacheDirectoryError, ValueError)):
        assert issubclass(cls, ffmip.Error) and issubclass(cls, builtin), cls
    from ffmip import bake

    assert bake.BakeError is ffmip.BakeError


@pytest.mark.parametrize("call", [
    lambda: ffmip.MipMap(np.zeros((2, 2), np.uint8)),
    lambda: ffmip.MipMap(np.zeros((2, 2), np.float32), wrap="mirrored"),
    lambda: ffmip.filter(ffmip.MipMap(np.zeros((2, 2), np.float32)), np.zeros((1, 3, 2))),
    lambda: ffmip.filter(np.zeros((2, 2)), np.zeros((1, 4, 2))),
    lambda: ffmip.filter(ffmip.MipMap(np.zeros((2, 2), np.float32)), np.zeros((1, 4, 2)), M=3),
    lambda: ffmip.set_worker_spin(-1),
    lambda: ffmip.set_worker_spin("1"),
    lambda: ffmip.tables.table_weights(16, "midpoint", 2, 4),
    lambda: ffmip.tables.table_weights(16, "round", 4, 4),
    lambda: ffmip.tables.table_weights(16, "midpoint", 4, 4, precision="half"),
])
def test_argument_errors_are_ffmip_errors(call):
    with pytest.raises(ffmip.Error):
        call()


def test_run_command_reports_an_error_in_one_line_and_lets_bugs_through(capsys):
    def bad_input(args):
        raise ffmip.BakeError("no such thing")

    def bug(args):
        raise KeyError("oops")

    assert errors.run_command(bad_input, None) == 2
    assert capsys.readouterr().err == "ffmip: error: no such thing\n"
    assert errors.run_command(lambda args: None, None) == 0
    assert errors.run_command(lambda args: 3, None) == 3
    with pytest.raises(KeyError):
        errors.run_command(bug, None)


def test_python_m_ffmip_gives_one_line_and_status_2():
    r = subprocess.run([sys.executable, "-c", BLOCK_BPY + "import runpy; runpy.run_module('ffmip', run_name='__main__')",
                        "bake", "--modes", "ffm", "--isotropy-limit", "0.5", "--image", "x"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.splitlines() == [r.stderr.strip()] and "isotropy_limit must be" in r.stderr
    assert "Traceback" not in r.stderr


def test_python_m_ffmip_shows_a_bugs_traceback(monkeypatch):
    from ffmip import __main__, tables

    def bug(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(tables, "_run_command", bug)
    with pytest.raises(ZeroDivisionError):
        __main__.main(["tables", "--check"])


def test_blender_command_line_handler_gives_status_2(capsys, monkeypatch):
    assert cli.main(["bake", "--modes", "ffm"]) == 2
    assert capsys.readouterr().err == (
        "ffmip: error: give the texture: --image NAME (an image in the .blend) or --image-file PATH\n"
    )
    assert cli.main(["bake", "--image", "x", "--options-from", "/nonexistent/stats.json"]) == 2
    assert "cannot read bake statistics" in capsys.readouterr().err

    def bug(args):
        raise RuntimeError("a bug")

    monkeypatch.setattr(cli, "run_bake", bug)
    with pytest.raises(RuntimeError):
        cli.main(["bake", "--image", "x"])
