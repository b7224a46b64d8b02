"""``python -m ffmip report``: speed against error of every mode and peer,
the paper's figures re-made and its claims checked, in one folder.

The folder (default ``ffmip-report/``) holds ``index.md`` and ``index.html``
(the same page), ``figures/*.png`` and ``data/*.json`` (every number the
page shows). It is regenerated, never edited. The scenes are built in this
process by ``ffmip.blender.scenes.BUILDERS`` (bpy needed); the plots need
matplotlib and ꟻLIP ``flip-evaluator`` (``pip install ffmip[report]``).
bpy and matplotlib are imported only when a report runs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import time
from pathlib import Path

from .._version import __version__
from ..errors import BakeError, run_command
from . import distribution, levels, measure, page, panels, speed_error, targets, temporal
from .peers import cycles
from . import scenes as scenes_module
from .context import ReportContext, Section, progress_line
from .peers import PEERS, peer_name

DEFAULT_OUT = "ffmip-report"
TITLE = "ffmip report: speed against error"

#: The page's sections after the summary and the targets, in page order; each
#: is ``section(ctx) -> Section``: the measures, the paper's figures, then
#: how many samples Cycles needs to match each mode.
SECTIONS = [speed_error.section, measure.section, levels.section, panels.section, temporal.section,
            distribution.section, cycles.section]


def _require(module: str, hint: str):
    try:
        return importlib.import_module(module)
    except ImportError:
        raise BakeError(f"the report needs {module}: {hint}") from None


def peers_section(ctx: ReportContext) -> Section:
    """Which peers ran, and why each that did not could not."""
    lines, data = [], {}
    if not ctx.peers:
        lines.append("No peer ran: " + ("this run was asked for none (--no-peers)." if PEERS else
                                        "no peer module is installed in this build (ffmip.report.peers.PEERS is empty)."))
    for peer in ctx.peers:
        name = peer_name(peer)
        got = sorted({r.spec.label for s in ctx.scenes for r in ctx.peer_results(s) if r.spec.family == name})
        reason = ctx.peer_unavailable.get(name)
        data[name] = {"modes": got, "unavailable": reason}
        lines.append(f"- **{name}**: " + (", ".join(got) if got else "no results") +
                     (f". Unavailable: {reason}" if reason else ""))
    return Section("Peers", "\n".join(lines), data)


def run(out, *, quick: bool, scenes: list[str] | None = None, peers: bool = True) -> Path:
    """Writes the report into folder ``out`` and returns its index.md.

    Args:
        out: the report folder (made if missing; its files replaced).
        quick: small scenes (96 x 96), a few modes, one timed run each.
        scenes: scene names (``ffmip.blender.scenes.BUILDERS`` keys and
            "synthetic:<set>"); None: every scene (quick: a few).
        peers: run :data:`ffmip.report.peers.PEERS` too.

    Raises:
        ffmip.BakeError: bpy, matplotlib, flip-evaluator or markdown missing.
        ffmip.OptionValueError: an unknown scene name.
    """
    t0 = time.perf_counter()
    hint = "pip install 'ffmip[report]' (matplotlib, flip-evaluator, markdown)"
    for module in ("matplotlib", "flip_evaluator", "markdown"):
        _require(module, hint)
    if scenes is None or any(not s.startswith("synthetic:") for s in scenes):
        _require("bpy", "pip install bpy (Python 3.11: bpy 4.5 with numpy<2; Python 3.13: bpy 5.1+)")
    out = Path(out)
    modes = measure.modes(quick)

    built = scenes_module.build(quick, scenes, modes, lambda what: progress_line(t0, what))
    ctx = ReportContext(out, quick=quick, scenes=built.scenes, modes=modes, peers=PEERS if peers else [],
                        started=t0)
    ctx.facts.update(bake_seconds=built.bake_seconds, bake_scene=built.bake_scene)
    measure.measures(ctx)
    body = []
    for f in SECTIONS:
        ctx.progress(f"section {f.__module__}")
        body.append(f(ctx))
    # Last: the targets read what the sections measured (a temporal section's flicker).
    verdict = targets.section(ctx)
    sections = [measure.summary(ctx, verdict.data["targets"]), verdict, *body, peers_section(ctx)]
    command = "python -m ffmip report" + (" --quick" if quick else "") + (
        f" --scenes {','.join(scenes)}" if scenes else "") + ("" if peers else " --no-peers")
    preamble = (f"Made by `{command}` with ffmip {__version__} on Python {platform.python_version()}, "
                f"{os.cpu_count()} hardware threads ({platform.machine()}); {len(ctx.scenes)} scenes, "
                f"{len(modes)} ffmip modes against `reference`. Regenerated, never edited: every number is in "
                "`data/*.json`.")
    meta = {"command": command, "version": __version__, "python": platform.python_version(),
            "cpus": os.cpu_count(), "quick": quick, "scenes": [s.key for s in ctx.scenes],
            "modes": [m.label for m in modes], "seconds": time.perf_counter() - t0}
    page.write(out, TITLE, preamble, sections, meta)
    ctx.progress(f"wrote {out / 'index.md'} and index.html ({time.perf_counter() - t0:.0f} s in all)")
    return out / "index.md"


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default=DEFAULT_OUT, help=f"report folder (default: ./{DEFAULT_OUT})")
    p.add_argument("--quick", action="store_true", help="small scenes, few modes, one timed run (minutes)")
    p.add_argument("--scenes", help="comma-separated scene names (BUILDERS keys, synthetic:<set>); default all")
    p.add_argument("--no-peers", action="store_true", help="do not run the peers (OpenImageIO, Cycles)")
    p.set_defaults(func=_run_args)


def add_command(subparsers) -> None:
    """Registers ``report`` on an argparse subparsers object."""
    _arguments(subparsers.add_parser("report", help="speed against error of every mode and peer, as a report "
                                     "folder (needs bpy, matplotlib, flip-evaluator)"))


def _run_args(args) -> int:
    wanted = [s.strip() for s in args.scenes.split(",") if s.strip()] if args.scenes else None
    run(args.out, quick=args.quick, scenes=wanted, peers=not args.no_peers)
    return 0


def main(argv: list[str] | None = None) -> int:
    """The report command's own entry point (``python -m ffmip report``'s
    arguments, without the word "report"); returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m ffmip report", description=__doc__.splitlines()[0])
    _arguments(parser)
    args = parser.parse_args(argv)
    return run_command(args.func, args)
