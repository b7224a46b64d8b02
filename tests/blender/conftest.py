"""Tests of the Blender layer; they need the bpy module (pip install bpy):
each module asks for it with conftest.require("bpy"), which skips it without
bpy, or fails it under FFMIP_REQUIRE_BPY=1 (./run test)."""

import pytest


@pytest.fixture
def scenes():
    """ffmip.blender.scenes, with the file emptied before the test."""
    from ffmip.blender import scenes as s

    s.reset()
    return s
