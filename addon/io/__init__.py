"""ffmip's input and output, bpy-free: image files through OpenImageIO
(:mod:`.files`), colour spaces through OpenColorIO as OpenImageIO exposes it
(:mod:`.colour`), and the command line's progress bar through tqdm
(:mod:`.progress`). Each module says what, if anything, is still written by
hand and why.

The package is ``ffmip.io``; inside ffmip every import is absolute or
explicitly relative, so it never hides the standard library's ``io``.
"""

from .colour import ColourConfig, ColourError, builtin_config
from .files import ImageFileError, atomic_write, read_texture, write_exr, write_gif, write_png
from .progress import progress_bar

__all__ = [
    "ColourConfig",
    "ColourError",
    "ImageFileError",
    "atomic_write",
    "builtin_config",
    "progress_bar",
    "read_texture",
    "write_exr",
    "write_gif",
    "write_png",
]
