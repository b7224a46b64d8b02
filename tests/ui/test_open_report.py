"""Open Report: enabled only where a report's index.html exists (the
preferences' folder, else the one shipped in the extension), and opens it."""

from pathlib import Path
from types import SimpleNamespace

import pytest
from conftest import require

bpy = require("bpy")

import ffmip  # noqa: E402
from ffmip.ui import preferences  # noqa: E402
from ffmip.ui.operators import open_report  # noqa: E402


@pytest.fixture
def opened(ui, monkeypatch):
    urls = []
    monkeypatch.setattr(open_report, "open_url", urls.append)
    return urls


def _index(folder):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "index.html").write_text("<html></html>")
    return folder / "index.html"


def test_disabled_without_a_report_and_says_how(opened, monkeypatch, tmp_path):
    monkeypatch.setattr(open_report, "extension_folder", lambda: tmp_path)  # ships no report
    assert not bpy.ops.ffmip.open_report.poll()
    with pytest.raises(RuntimeError):
        bpy.ops.ffmip.open_report()
    assert opened == [] and "python -m ffmip report" in open_report.HOW_TO_MAKE


def test_opens_the_shipped_report(opened, monkeypatch, tmp_path):
    index = _index(tmp_path / "docs" / "report")
    monkeypatch.setattr(open_report, "extension_folder", lambda: tmp_path)
    assert bpy.ops.ffmip.open_report.poll()
    assert bpy.ops.ffmip.open_report() == {"FINISHED"}
    assert opened == [index.resolve().as_uri()]


def test_the_preferences_folder_wins(opened, monkeypatch, tmp_path):
    _index(tmp_path / "docs" / "report")
    mine = _index(tmp_path / "mine")
    monkeypatch.setattr(open_report, "extension_folder", lambda: tmp_path)
    monkeypatch.setattr(preferences, "get", lambda context: SimpleNamespace(report_dir=str(tmp_path / "mine")))
    assert bpy.ops.ffmip.open_report() == {"FINISHED"}
    assert opened == [mine.resolve().as_uri()]
    monkeypatch.setattr(preferences, "get", lambda context: SimpleNamespace(report_dir=str(tmp_path / "none")))
    assert not bpy.ops.ffmip.open_report.poll()


def test_extension_folder_is_the_registered_module(ui):
    assert preferences.FFMIP_Preferences.bl_idname == "ffmip"  # registered without an extension
    assert open_report.extension_folder() == Path(ffmip.__file__).parent
