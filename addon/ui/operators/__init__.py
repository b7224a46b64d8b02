"""The add-on's operators, one per module; each module exports ``classes``
and may export ``handlers``, (``bpy.app.handlers`` list, function) pairs.
``ffmip.ui.register()`` registers the classes and handlers of every module
in MODULES, in order."""

MODULES = (
    "bake",
    "open_output_folder",
    "apply_to_materials",
    "compare_in_compositor",
    "render_comparison_sheet",
    "write_farm_job",
    "open_report",
)
