"""The Blender layer: scene -> footprints, bpy images -> textures, the bake,
the Footprint Texture node and materials, compositor comparisons, the scene
builders and the ``ffmip`` command line.

Importing this package does not import bpy; each name below imports its
module (and bpy) on first use, so ``python -m ffmip`` and the bpy-free core
keep working where bpy is absent.
"""

from __future__ import annotations

import importlib

_LAZY = {
    "Footprints": "scene_footprints",
    "FootprintError": "scene_footprints",
    "footprints": "scene_footprints",
    "camera_rays": "scene_footprints",
    "image_texels": "images",
    "bake_scene": "bake",
    "Bake": "bake",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{module}", __name__), name)
