"""ffmip: Fast Footprint MIPmapping for Blender.

The package is bpy-free: ``import ffmip`` needs only numpy and the native
extension, and has no side effects (it chooses no cache folder and touches no
file). This module only re-exports the public API; the Blender layer lives
in its own subpackages and imports bpy only when it is used.
"""

from ._native import FilterPath, isa, supported_isas
from ._version import __version__
from .api import TEXEL_LIMIT, FilterResult, MipMap, filter, paper_premise
from .cache import clear_table_memory, set_cache_directory, table_cache_stats
from .errors import BakeError, CacheDirectoryError, Error, FootprintError, OptionTypeError, OptionValueError
from .options import MODES, SNAPPINGS, TABLE_M, WRAPS, FilterOptions
from .tables import table_sizes
from .workers import set_worker_spin, worker_spin

__all__ = [
    "BakeError",
    "CacheDirectoryError",
    "Error",
    "FilterOptions",
    "FilterPath",
    "FilterResult",
    "FootprintError",
    "MODES",
    "MipMap",
    "OptionTypeError",
    "OptionValueError",
    "SNAPPINGS",
    "TABLE_M",
    "TEXEL_LIMIT",
    "WRAPS",
    "clear_table_memory",
    "filter",
    "isa",
    "paper_premise",
    "set_cache_directory",
    "set_worker_spin",
    "supported_isas",
    "table_cache_stats",
    "table_sizes",
    "worker_spin",
]
