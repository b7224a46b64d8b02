"""The ``bake`` and ``demo`` commands, one parser for both ways in:

- ``python -m ffmip bake scene.blend --image NAME --modes ... --out DIR``
  (with the bpy module installed), and
- ``blender -b scene.blend -c ffmip bake --image NAME ...`` (the command line
  the extension registers with ``bpy.utils.register_cli_command``).

The bake's filter options are the generated flags of ``ffmip.FilterOptions``
(one per field but ``mode``: ``--M``, ``--isotropy-limit``, ...); a bake can be
re-run from one of its ``stats.json`` files with ``--options-from``. Bad
input ends a command with one line on stderr and exit status 2
(``ffmip.errors.run_command``), in the command line's words (``--camera``,
not the API's ``camera=``); Ctrl-C ends a bake with what it finished and
exit status 130. Importing this module does not import bpy; running a
command does.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from .. import api, farm, io, metrics
from .. import bake as writer
from .. import options as filter_options
from ..errors import INTERRUPTED_EXIT_STATUS, Error, run_command

DEMO_DEFAULT_OUT = "ffmip-demo"

BAKE_DESCRIPTION = """\
Bakes the camera view of a .blend file with each filter mode: per mode and
frame, OUT/<mode>/frame_NNNN.exr (float, scene-linear, alpha = the
footprint mask), a PNG preview, and OUT/<mode>/stats.json (the options,
texture and view, and per frame its time, texels per pixel and paths).

An OUT that already holds a bake with the same options, texture and view is
resumed: frames whose EXR, PNG and stats.json entry exist are kept, the
others baked, so after Ctrl-C (or a full disk) the same command finishes the
job. An OUT holding a bake of other options is refused; --clean removes
ffmip's files there first (frame files and stats.json in its mode folders,
nothing else). Files ffmip did not write are never overwritten.
"""

# The beginning of a .blend file: uncompressed, gzip (Blender < 3.0) or zstd.
BLEND_MAGICS = (b"BLENDER", b"\x1f\x8b", b"\x28\xb5\x2f\xfd")

# API wording in messages -> the command line's: an argument name -> its flag.
_CLI_WORDS = (
    (re.compile(r"\b(camera|objects|uv_map|image_file|image)="), lambda m: "--" + m.group(1).replace("_", "-")),
    (re.compile(r"^objects(?=:| is)"), "--objects"),
    (re.compile(r"\(clean=True\)"), "(--clean)"),
)


def command_line_wording(message: str) -> str:
    """A message of the API in the command line's words: ``camera=`` ->
    ``--camera``, ``objects:`` -> ``--objects:``, ``(clean=True)`` ->
    ``(--clean)``."""
    for pattern, replacement in _CLI_WORDS:
        message = pattern.sub(replacement, message)
    return message


def _int_in(lo: int, hi: int):
    """An argparse type: an int in lo..hi, else a usage error saying so."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number in {lo}..{hi}, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi}, got {value}")
        return value
    return parse


def _bake_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("blend", nargs="?", help="the .blend file to open (needed by python -m ffmip; inside Blender, "
                   "default: the file already open)")
    p.add_argument("--image", help="name of the scene's image to filter (its materials pick the target objects)")
    p.add_argument("--image-file", help="read the texture from this file with OpenImageIO instead (with --image, "
                   "that image still picks the objects and the wrap)")
    p.add_argument("--colorspace",
                   help="colour space of --image-file: auto (default, from the file), srgb, linear, or any colour "
                   "space of Blender's OCIO configuration (e.g. ACEScg, 'AgX Base sRGB', Non-Color); stats.json "
                   "records the one it resolved to")
    p.add_argument("--modes", help=f"comma-separated modes or 'all' (default: all, or the mode of --options-from): "
                   f"{', '.join(api.MODES)}")
    p.add_argument("--out", default="ffmip-bake", help="output folder (default: ./ffmip-bake); one holding the same "
                   "bake is resumed, one holding another bake refused (see --clean)")
    p.add_argument("--clean", action="store_true", help="first remove ffmip's files from OUT's mode folders (its "
                   "frame files and stats.json; nothing else)")
    p.add_argument("--frames", help="N, A-B, A-B:STEP or 'scene' (default: the current frame)")
    p.add_argument("--scene", help="scene name (default: the active scene)")
    p.add_argument("--camera", help="camera object (default: the scene's camera)")
    p.add_argument("--objects", help="comma-separated target objects (default: meshes using the image)")
    p.add_argument("--uv-map", help="UV map name (default: each mesh's active render UV map)")
    p.add_argument("--wrap", choices=api.WRAPS, help="texture wrap (default: the Image Texture node's extension)")
    p.add_argument("--options-from", metavar="STATS_JSON",
                   help="take the mode, filter options, wrap and UV map from OUT/<mode>/stats.json of an earlier bake "
                   "(flags given here override them)")
    p.add_argument("--no-timing", action="store_true", help="write null timings, so reruns give identical bytes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    filter_options.add_arguments(p, exclude=("mode",))


def add_commands(subparsers, *, inside_blender: bool = False) -> None:
    """Registers ``bake``, ``demo``, the farm's commands and ``report`` on an
    argparse subparsers object;
    ``inside_blender``: for ``blender -c ffmip``, where ``bake`` may bake the
    file already open (``python -m ffmip bake`` needs a .blend)."""
    p = subparsers.add_parser("bake", help="bake a .blend camera view with every filter mode (needs bpy)",
                              description=BAKE_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    _bake_arguments(p)
    p.set_defaults(func=run_bake, inside_blender=inside_blender)
    d = subparsers.add_parser("demo", help="the paper's checkerboard scene, baked with every mode (needs bpy)",
                              description="Builds the paper's scene (a checkerboard of 16 x 16 squares on a plane seen "
                              "at a grazing angle), bakes it with each mode and prints each mode's time, texels per "
                              "pixel and error against the exact box filter (reference).")
    d.add_argument("--out", default=DEMO_DEFAULT_OUT, help=f"output folder (default: ./{DEMO_DEFAULT_OUT})")
    d.add_argument("--size", type=_int_in(1, 4096), default=600, metavar="PIXELS",
                   help="image width and height, 1..4096 (default 600)")
    d.add_argument("--checker-size", type=_int_in(16, 8192), default=1024, metavar="TEXELS",
                   help="the checkerboard texture's width and height, 16..8192 (default 1024)")
    d.add_argument("--modes", default="all", help="comma-separated modes or 'all' (default)")
    d.add_argument("--threads", type=_int_in(0, 4096), default=0,
                   help="worker threads, 0 = one per hardware thread (default 0)")
    d.add_argument("--save-blend", action="store_true", help="also save the scene as OUT/checkerboard.blend")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.set_defaults(func=run_demo)
    farm.add_commands(subparsers, _bake_arguments)
    from .. import report  # bpy-free until it runs

    report.add_command(subparsers)


def _import_bpy():
    try:
        import bpy
    except ImportError:
        raise writer.BakeError(
            "this command needs Blender's Python module: pip install bpy (Python 3.11: bpy 4.5/5.0 with numpy<2; "
            "Python 3.13: bpy 5.1+), or run it inside Blender: blender -b FILE -c ffmip bake ..."
        ) from None
    return bpy


def _bake_options(args):
    """(FilterOptions, modes, wrap, uv_map) of a ``bake`` command line: those
    recorded in ``--options-from``'s stats.json, if given, with the flags given
    here overriding them."""
    modes, wrap, uv_map, base = args.modes or "all", args.wrap, args.uv_map, None
    if args.options_from:
        base, recorded = writer.options_from_stats(args.options_from)
        modes = args.modes or base.mode
        wrap = args.wrap or recorded["wrap"]
        uv_map = args.uv_map or recorded["uv_map"]
    return filter_options.options_from_args(args, base), modes, wrap, uv_map


def _open_blend(bpy, name: str) -> None:
    """Opens the .blend file ``name``, refusing in one line what is not one."""
    path = Path(name)
    if not path.is_file():
        raise writer.BakeError(f"no such .blend file: {name}")
    try:
        with path.open("rb") as f:
            head = f.read(8)
    except OSError as e:
        raise writer.BakeError(f"cannot read {name}: {e.strerror}") from None
    if not head:
        raise writer.BakeError(f"{name} is not a .blend file: it is empty")
    if not head.startswith(BLEND_MAGICS):
        raise writer.BakeError(f"{name} is not a .blend file: it does not begin as one (BLENDER, or gzip or zstd "
                               "compressed)")
    try:
        bpy.ops.wm.open_mainfile(filepath=str(path.resolve()))
    except RuntimeError as e:  # Blender's report, e.g. 'Error: Loading "x" failed: ...: Missing DNA block'
        reason = str(e).strip().rsplit(": ", 1)[-1]
        raise writer.BakeError(f"{name} is not a readable .blend file (truncated or damaged?): {reason}") from None


def run_bake(args) -> int:
    try:
        return _bake(args)
    except Error as e:
        raise type(e)(command_line_wording(str(e))) from None


def _bake(args) -> int:
    if not (args.image or args.image_file):
        raise writer.BakeError("give the texture: --image NAME (an image in the .blend) or --image-file PATH")
    if args.colorspace is not None and not args.image_file:
        raise writer.BakeError("--colorspace is the colour space of --image-file; without one it means nothing "
                               "(a scene image has its own, in Blender)")
    options, modes, wrap, uv_map = _bake_options(args)  # bad options fail before Blender loads
    if not args.blend and not args.inside_blender:
        raise writer.BakeError("give the .blend file to bake: python -m ffmip bake scene.blend ... (without one, "
                               "Blender's empty default scene would be baked)")
    bpy = _import_bpy()
    from . import bake

    if args.blend:
        _open_blend(bpy, args.blend)
    elif not bpy.data.filepath:
        bake.print_warning("no .blend file is open: baking the scene in memory (Blender's default scene unless a "
                           "script built another)")
    scene = bpy.context.scene
    if args.scene:
        scene = bpy.data.scenes.get(args.scene)
        if scene is None:
            raise writer.BakeError(f"no scene named {args.scene!r}")
    objects = [o.strip() for o in args.objects.split(",") if o.strip()] if args.objects else None
    job = bake.Bake(
        scene, out=args.out, image=args.image, image_file=args.image_file, colorspace=args.colorspace or "auto",
        modes=modes, frames=args.frames, camera=args.camera, objects=objects, uv_map=uv_map, options=options,
        wrap=wrap, timing=not args.no_timing, resume=True, clean=args.clean,
        warn=lambda message: bake.print_warning(command_line_wording(message)),
    )
    try:
        res = job.run(progress=not args.quiet)
    except KeyboardInterrupt:
        res = job.result
        done = res.finished_frames()
        print(f"ffmip: interrupted: {len(done)} of {len(res.frames)} frames finished for every mode"
              f"{' (' + writer.describe_frames(done) + ')' if done else ''} in {res.out}, no partial file left; "
              "run the same command again to bake the rest", file=sys.stderr)
        return INTERRUPTED_EXIT_STATUS
    kept = sorted({f for frames in res.kept.values() for f in frames if f in res.frames})
    print(f"wrote {len(res.files)} files for {len(res.modes)} modes x {len(res.frames)} frames to {res.out}"
          + (f" (kept frames {writer.describe_frames(kept)} of the earlier run)" if kept else ""))
    return 0


def summary_table(res) -> str:
    """Time, texels per pixel and RMSE against ``reference`` per mode, for
    the last frame of a bake."""
    ref = res.last.get("reference")
    lines = [f"{'mode':<20} {'time ms':>9} {'texels/px':>10} {'RMSE vs reference':>18}", "-" * 60]
    for mode in res.modes:
        st = res.stats[mode][-1]
        t = st["timing"]["filter_s"] * 1000 if st["timing"] else float("nan")
        err = metrics.rmse(res.last[mode], ref, res.mask) if ref is not None else float("nan")
        lines.append(f"{mode:<20} {t:>9.1f} {st['texels_per_pixel']:>10.2f} {err:>18.5f}")
    st = res.stats.get("ffm_adaptive")
    if st:
        d = st[-1]["path_distribution"]
        n = max(d["pixels_filtered"], 1)
        # "other": the paths beyond the paper's table, by name (collapsed, level fallback, ...).
        named = ("TRILINEAR", "BILINEAR", "FFM", "FFM_TWO_WINDOWS")
        others = ", ".join(f"{name.lower()} {100 * count / n:.1f}%"
                           for name, count in sorted(st[-1]["paths"].items()) if name not in named)
        lines += ["", f"ffm_adaptive paths over {d['pixels_filtered']} pixels: "
                  f"trilinear {100 * d['trilinear'] / n:.1f}%, bilinear {100 * d['bilinear'] / n:.1f}%, "
                  f"FFM (M texels) {100 * d['ffm'] / n:.1f}%, two windows (up to 2M) {100 * d['ffm_two_windows'] / n:.1f}%, "
                  f"other {100 * d['other'] / n:.1f}%" + (f" ({others})" if others else ""),
                  "(other: footprints sent to FFM that its window tables do not weigh: collapsed by snapping or "
                  "thinner than midline_width, filtered along their midline; too large for any level, by trilinear)"]
    return "\n".join(lines) + "\n"


def run_demo(args) -> int:
    import time

    t0 = time.perf_counter()
    _import_bpy()
    from . import bake, scenes

    scene = scenes.checkerboard(size=args.size, texture=args.checker_size)
    out = Path(args.out)
    if args.save_blend:
        import bpy

        out.mkdir(parents=True, exist_ok=True)
        bpy.ops.wm.save_as_mainfile(filepath=str((out / "checkerboard.blend").resolve()), compress=True)
    modes = writer.check_modes(args.modes)
    if "reference" not in modes:
        modes.append("reference")
    # warm_up: the table's first row would otherwise time the cold start (threads, MIP levels, tables).
    res = bake.bake_scene(scene, out=out, image="checkerboard", modes=modes, threads=args.threads,
                          progress=not args.quiet, warm_up=True)
    table = summary_table(res)
    head = (f"ffmip demo: the paper's checkerboard ({args.checker_size}x{args.checker_size}, 16x16 squares) on a plane "
            f"seen at a grazing angle, {args.size}x{args.size} pixels\n\n")
    io.atomic_write(out / "summary.txt", (head + table).encode())
    print(head + table, end="")
    print(f"\nimages, stats.json per mode and summary.txt in {out}/ ({time.perf_counter() - t0:.1f} s in all)")
    return 0


def main(argv=None) -> int:
    """Entry point of ``blender -c ffmip ...``: ``bake``, ``demo``, ``report``, ..."""
    parser = argparse.ArgumentParser(prog="blender -b [FILE] -c ffmip",
                                     description="ffmip's bake and demo inside Blender (see python -m ffmip --help)")
    sub = parser.add_subparsers(dest="command", required=True)
    add_commands(sub, inside_blender=True)
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse's --help and usage errors
        return int(e.code or 0)
    return run_command(args.func, args)


# ---- Registration of the Blender command line ------------------------------------------

_handle = None


def register() -> None:
    """Registers ``blender -c ffmip`` (Blender 4.2+); call from the
    extension's register()."""
    global _handle
    import bpy

    if _handle is None and hasattr(bpy.utils, "register_cli_command"):
        _handle = bpy.utils.register_cli_command("ffmip", main)


def unregister() -> None:
    global _handle
    import bpy

    if _handle is not None:
        bpy.utils.unregister_cli_command(_handle)
        _handle = None
