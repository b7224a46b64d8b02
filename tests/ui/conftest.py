"""Tests of the add-on's interface; they need the bpy module (each bpy test
module skips itself without it; test_job.py needs no bpy)."""

import pytest


@pytest.fixture
def blank():
    """ffmip.blender.scenes, with the file emptied (factory settings) first."""
    pytest.importorskip("bpy", reason="needs the bpy module: pip install bpy")
    from ffmip.blender import scenes

    scenes.reset()
    return scenes


@pytest.fixture
def ui(blank):
    """ffmip.ui registered on an emptied file, unregistered afterwards."""
    import ffmip.ui

    ffmip.ui.register()
    yield ffmip.ui
    ffmip.ui.unregister()
