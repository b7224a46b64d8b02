"""Tests of the Blender layer; they need the bpy module (pip install bpy) and
are skipped without it (each module skips itself)."""

import pytest


@pytest.fixture
def scenes():
    """ffmip.blender.scenes, with the file emptied before the test."""
    from ffmip.blender import scenes as s

    s.reset()
    return s
