"""Tests of the add-on's interface; they need the bpy module (each bpy test
module skips itself without it; test_job.py needs no bpy)."""

import pytest
from conftest import require


@pytest.fixture
def blank():
    """ffmip.blender.scenes, with the file emptied (factory settings) first."""
    require("bpy")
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


@pytest.fixture
def board(ui, blank, tmp_path):
    """A small checkerboard scene whose ffmip settings bake two modes to tmp_path/out."""
    import bpy

    scene = blank.checkerboard(size=24, texture=32, squares=4)
    s = scene.ffmip
    s.image = bpy.data.images["checkerboard"]
    s.use_default_modes = False
    s.modes = {"trilinear", "ffm"}
    s.output_dir = str(tmp_path / "out")
    return scene
