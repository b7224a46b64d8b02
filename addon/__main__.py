"""Command line: ``python -m ffmip <command>``.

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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ffmip", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    tables.add_command(sub)
    blender_cli.add_commands(sub)
    args = parser.parse_args(argv)
    return run_command(args.func, args)


if __name__ == "__main__":
    sys.exit(main())
