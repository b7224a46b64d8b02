"""Where the weighting tables are cached on disk.

Tables are cheap to build (milliseconds to a second for M = 64) but are built
once per process per shape; the disk cache keeps them between runs. Files are
keyed by the package version and the table's parameters and verified by a
checksum on load; a file that fails is rebuilt, never trusted.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from . import _native
from ._version import __version__


def default_cache_directory() -> Path:
    """The user's cache folder for ffmip: ``$FFMIP_CACHE_DIR`` if set, else the
    platform's cache location (XDG on Linux, ``~/Library/Caches`` on macOS,
    ``%LOCALAPPDATA%`` on Windows) with ``ffmip`` appended."""
    override = os.environ.get("FFMIP_CACHE_DIR")
    if override is not None:
        return Path(override)
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "ffmip"


def set_cache_directory(directory: str | os.PathLike | None) -> None:
    """Use ``directory`` for the table cache; ``None`` or ``""`` keeps tables in
    memory only."""
    _native.set_cache_directory("" if directory is None else os.fspath(directory), __version__)


def table_cache_stats() -> dict:
    """Counts since start-up: tables ``built``, ``loaded`` from disk, files
    ``rejected`` (damaged or stale, then rebuilt) and ``written``."""
    return dict(_native.table_cache_stats())


def clear_table_memory() -> None:
    """Drops the in-memory tables (the disk cache stays). Call it only while no
    filter call is running."""
    _native.clear_table_memory()


set_cache_directory(default_cache_directory())
