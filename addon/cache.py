"""Where the weighting tables are cached on disk.

A table is built once per process per shape, at a cost that grows steeply
with M (a weight for every texel and every triangle of snap positions); the
disk cache keeps them between runs. Files are
keyed by the package version and the table's parameters and verified by a
checksum on load; a file that fails is rebuilt, never trusted. The folder is
treated as untrusted (it may be shared): links are never followed, only
regular files are read, and tables are written to a temporary of their own,
then renamed into place (``tables.h`` has the details).

Importing ffmip chooses no folder: the first call that needs a table takes
:func:`default_cache_directory` unless :func:`set_cache_directory` came first,
so a Blender extension can point the cache at its own user folder in
``register()`` before anything is filtered.
"""

from __future__ import annotations

import os
from pathlib import Path

from . import _native
from ._version import __version__
from .errors import CacheDirectoryError, OptionTypeError

# Whether the table cache's folder has been chosen, by set_cache_directory() or
# by the first call that needs a table; until then the native cache has none.
_chosen = False


def default_cache_directory() -> Path | None:
    """The user's cache folder for ffmip: ``$FFMIP_CACHE_DIR`` if set (None,
    memory only, if it is set empty; a relative value is returned as it is and
    taken against the current directory when the folder is chosen, by the
    first call that needs a table), else
    ``platformdirs.user_cache_dir("ffmip")`` (``~/.cache/ffmip`` or
    ``$XDG_CACHE_HOME/ffmip`` on Linux, ``~/Library/Caches/ffmip`` on macOS,
    ``%LOCALAPPDATA%\\ffmip\\Cache`` on Windows). Creates nothing."""
    override = os.environ.get("FFMIP_CACHE_DIR")
    if override is not None:
        return Path(override) if override else None
    import platformdirs  # only here: choosing the folder is the first table's business

    return Path(platformdirs.user_cache_dir("ffmip", appauthor=False))


def set_cache_directory(directory: str | os.PathLike | None) -> None:
    """Use ``directory`` for the table cache from now on; ``None`` or ``""``
    keeps tables in memory only, never the current directory. A relative path
    is made absolute now, against the current directory, so that later changes
    of directory do not move the cache. The folder is created when the first
    table is written into it. Calling it again (even with the same folder)
    also retries table paths found unwritable earlier.

    Raises:
        OptionTypeError: ``directory`` is not a str, path or None.
        CacheDirectoryError: ``directory`` names an existing file.
    """
    global _chosen
    if directory is None:
        directory = ""
    if not isinstance(directory, (str, os.PathLike)):
        raise OptionTypeError(f"directory must be a str, an os.PathLike or None, got {type(directory).__name__}")
    directory = os.fspath(directory)
    if not isinstance(directory, str):
        raise OptionTypeError(f"directory must be a text path, got {type(directory).__name__}")
    if directory:
        directory = os.path.abspath(directory)
        if os.path.exists(directory) and not os.path.isdir(directory):
            raise CacheDirectoryError(f"table cache directory {directory!r} is a file, not a folder")
    _native.set_cache_directory(directory, __version__)
    _chosen = True


def choose_default_directory() -> None:
    """Gives the table cache :func:`default_cache_directory` unless a folder
    has been chosen already; every entry point that may need a table calls it
    first."""
    if not _chosen:
        set_cache_directory(default_cache_directory())


def table_cache_stats() -> dict:
    """Counts since start-up: tables ``built``, ``loaded`` from disk, files
    ``rejected`` (damaged, stale, a link or not a regular file: then rebuilt
    and written over; a path that cannot be written over, such as a directory,
    counts once and is reported once on stderr, and that table stays in memory
    only) and ``written``."""
    return dict(_native.table_cache_stats())


def clear_table_memory() -> None:
    """Drops the cache's in-memory tables (the disk cache stays). Safe at any
    time, from any thread: a filter call running meanwhile holds the tables it
    uses until it returns, and the next call loads or builds them again."""
    _native.clear_table_memory()
