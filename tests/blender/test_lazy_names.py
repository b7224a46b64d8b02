"""ffmip.blender's lazily imported names all exist."""

from conftest import require

require("bpy")

import ffmip.blender


def test_every_listed_name_resolves():
    for name in ffmip.blender.__all__:
        assert getattr(ffmip.blender, name) is not None, name
