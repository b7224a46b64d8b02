"""The extension's top-level module, imported by Blender as
``bl_ext.<repo>.ffmip`` (``tools/package.py`` stages it as the zip's
``__init__.py``).

The add-on itself is the ``ffmip`` package from the bundled wheel, whose
native core is compiled per Python version, so this module holds no code of
its own: it hands ``ffmip.ui`` the extension's package name, which the
add-on preferences' ``bl_idname`` and the extension's user folder are keyed
by. It is not part of the ``ffmip`` package (CMakeLists.txt leaves it out of
the wheel).
"""


def register() -> None:
    from ffmip import ui

    ui.register(__package__)


def unregister() -> None:
    from ffmip import ui

    ui.unregister()
