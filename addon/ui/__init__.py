"""The Blender add-on's interface: the scene settings, the add-on
preferences, the Bake and Open output folder operators, and the panels
(Properties > Render, and the shader editor's sidebar tab "ffmip").

Only registration lives here (node_wrangler's layout): ``properties.py``,
``preferences.py``, ``operators/`` (one operator per module, listed in
``operators.MODULES``) and ``interface.py`` (panels). bpy is imported when
:func:`register` runs, so ``import ffmip.ui`` works without it and
``ffmip.ui.job`` stays bpy-free.
"""

from __future__ import annotations

import importlib

_registered: tuple = ()


def _classes() -> tuple:
    """Every class to register, in order: property groups before what
    points to them, parent panels before their sub-panels."""
    from . import interface, operators, preferences, properties

    ops = tuple(cls for name in operators.MODULES
                for cls in importlib.import_module(f".operators.{name}", __name__).classes)
    return properties.classes + preferences.classes + ops + interface.classes


def register(extension_package: str | None = None) -> None:
    """Registers the add-on's classes and properties and the ``blender -c
    ffmip`` command line.

    ``extension_package``: the extension's ``__package__``
    (``bl_ext.user_default.ffmip``); the add-on preferences are registered
    under it and the table cache moves to the extension's user folder
    (unless the preferences name one). None (a plain ``import ffmip``, as in
    tests) registers the preferences under ``ffmip`` and leaves the cache alone.
    """
    global _registered
    import bpy

    from ..blender import cli
    from . import preferences, properties

    if _registered:
        raise RuntimeError("ffmip.ui is already registered; call ffmip.ui.unregister() first")
    preferences.FFMIP_Preferences.bl_idname = extension_package or __package__.rpartition(".")[0]
    classes = _classes()
    done = []
    try:
        for cls in classes:
            bpy.utils.register_class(cls)
            done.append(cls)
        properties.attach()
    except BaseException:
        for cls in reversed(done):
            bpy.utils.unregister_class(cls)
        raise
    _registered = classes
    cli.register()
    if extension_package is not None:
        preferences.apply_cache_directory(bpy.context)


def unregister() -> None:
    """Removes everything :func:`register` added. The scene settings stay
    stored in each scene (``scene["ffmip"]``) and come back on the next register."""
    global _registered
    import bpy

    from ..blender import cli
    from . import properties

    cli.unregister()
    properties.detach()
    for cls in reversed(_registered):
        bpy.utils.unregister_class(cls)
    _registered = ()
