"""Command line: ``python -m ffmip <command>`` (see :data:`DESCRIPTION`).

Each command lives in the module that does the work and contributes an
``add_command(subparsers)`` function that registers its parser and sets
``func`` on it. Bad input (an ``ffmip.Error``) ends a command with one line on
stderr and exit status 2; any other exception is a bug and shows its
traceback.
"""

from __future__ import annotations

import argparse
import sys

from . import tables
from .blender import cli as blender_cli
from .errors import run_command

DESCRIPTION = """\
ffmip filters textures over each pixel's footprint with Fast Footprint
MIPmapping (Huettner & Strasser 1999) and with the filters it is measured
against (trilinear, EWA, the exact box filter, ...), and bakes the camera
view of a Blender scene with each of them.

First run: python -m ffmip demo   (the paper's checkerboard scene with every
mode: images and a time/error table in ./ffmip-demo)
"""


def main(argv: list[str] | None = None) -> int:
    """Runs ``python -m ffmip`` with ``argv`` (default: sys.argv[1:]);
    returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m ffmip", description=DESCRIPTION,
                                     epilog="python -m ffmip COMMAND --help says more about each command.",
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    tables.add_command(sub)
    blender_cli.add_commands(sub)
    args = parser.parse_args(argv)
    return run_command(args.func, args)


if __name__ == "__main__":
    sys.exit(main())
