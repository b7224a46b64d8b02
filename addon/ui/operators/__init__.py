"""The add-on's operators, one per module; each module exports ``classes``.
``ffmip.ui.register()`` registers the classes of every module in MODULES, in order."""

MODULES = (
    "bake",
    "open_output_folder",
)
