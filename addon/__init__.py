"""ffmip: Fast Footprint MIPmapping for Blender.

The package is bpy-free: ``import ffmip`` needs only numpy and the native
extension. The Blender layer lives in its own subpackages and imports bpy
only when it is used.
"""

from ._native import Path
from .api import MODES, TEXEL_LIMIT, FilterResult, MipMap, filter, paper_premise
from .cache import clear_table_memory, set_cache_directory, table_cache_stats
from .tables import table_sizes
from .workers import set_worker_spin, worker_spin

from ._version import __version__

__all__ = [
    "MODES",
    "FilterResult",
    "MipMap",
    "Path",
    "TEXEL_LIMIT",
    "clear_table_memory",
    "filter",
    "paper_premise",
    "set_cache_directory",
    "set_worker_spin",
    "table_cache_stats",
    "table_sizes",
    "worker_spin",
]

