"""One operator module per file; ``ffmip.ui`` registers each listed module's ``classes``."""

MODULES = ("apply_to_materials",)
