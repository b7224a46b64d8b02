"""The errors a user can cause, all under :class:`Error`.

Every exception ffmip raises for bad input (a wrong argument, a scene that
cannot be baked, an unusable cache folder) is an :class:`Error`, so a caller
catches ``ffmip.Error`` for "the input was wrong" and lets anything else (a
bug) propagate. The argument errors are also ``TypeError`` / ``ValueError``,
as Python's own are, and the messages name the argument at fault.

The command lines (``python -m ffmip ...``, ``blender -c ffmip ...``) turn an
:class:`Error` into one line on stderr and exit status 2, and Ctrl-C into
one line and exit status 130 (:func:`run_command`); any other exception
keeps its traceback.
"""

from __future__ import annotations

import sys


class Error(Exception):
    """Base of every error that bad input causes; the message says what was
    wrong and, where it can, what to do instead."""


class OptionTypeError(Error, TypeError):
    """An argument (a filter option, texels, quads, ...) of the wrong type;
    the message names it."""


class OptionValueError(Error, ValueError):
    """An argument of the right type but a value outside what it allows; the
    message names it and what it allows."""


class BakeError(Error, ValueError):
    """A bake cannot run as asked (no texture, no such .blend, scene or
    frame range, an unreadable texture file); the message says why."""


class FootprintError(Error, ValueError):
    """A scene cannot give footprints (no camera, a panoramic camera, a mesh
    without the UV map, ...); the message says which and why."""


class CacheDirectoryError(Error, ValueError):
    """The table cache folder cannot be used (it names an existing file)."""


#: The exit status of a command that failed on bad input (argparse's own).
USAGE_EXIT_STATUS = 2

#: The exit status of a command stopped by Ctrl-C (SIGINT), as a shell reports one (128 + 2).
INTERRUPTED_EXIT_STATUS = 130


def run_command(func, args) -> int:
    """Runs a command's ``func(args)`` and returns its exit status: its own
    (None counts as 0), 2 after one line ``ffmip: error: ...`` on stderr
    when it raises an :class:`Error`, or 130 after one line when Ctrl-C
    interrupts it (a command that can say what it finished catches
    KeyboardInterrupt itself). Other exceptions propagate."""
    try:
        return func(args) or 0
    except Error as e:
        print(f"ffmip: error: {e}", file=sys.stderr)
        return USAGE_EXIT_STATUS
    except KeyboardInterrupt:
        print("ffmip: interrupted", file=sys.stderr)
        return INTERRUPTED_EXIT_STATUS
