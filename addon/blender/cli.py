"""The ``bake`` and ``demo`` commands, one parser for both ways in:

- ``python -m ffmip bake scene.blend --image NAME --modes ... --out DIR``
  (with the bpy module installed), and
- ``blender -b scene.blend -c ffmip bake --image NAME ...`` (the command line
  the extension registers with ``bpy.utils.register_cli_command``).

The bake's filter options are the generated flags of ``ffmip.FilterOptions``
(one per field but ``mode``: ``--M``, ``--isotropy-limit``, ...); a bake can be
re-run from one of its ``stats.json`` files with ``--options-from``. Bad
input ends a command with one line on stderr and exit status 2
(``ffmip.errors.run_command``). Importing this module does not import bpy;
running a command does.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import api, farm, io, metrics
from .. import bake as writer
from .. import options as filter_options
from ..errors import run_command

DEMO_DEFAULT_OUT = "ffmip-demo"


def _bake_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("blend", nargs="?", help="the .blend file to open (default: the file already open in Blender)")
    p.add_argument("--image", help="name of the scene's image to filter (its materials pick the target objects)")
    p.add_argument("--image-file", help="read the texture from this file with OpenImageIO instead (with --image, "
                   "that image still picks the objects and the wrap)")
    p.add_argument("--colorspace", default="auto",
                   help="colour space of --image-file: auto (default, from the file), srgb, linear, or any colour "
                   "space of Blender's OCIO configuration (e.g. ACEScg, 'AgX Base sRGB', Non-Color)")
    p.add_argument("--modes", help=f"comma-separated modes or 'all' (default: all, or the mode of --options-from): "
                   f"{','.join(api.MODES)}")
    p.add_argument("--out", default="ffmip-bake", help="output folder (default: ./ffmip-bake)")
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


def add_commands(subparsers) -> None:
    """Registers ``bake``, ``demo``, the farm's commands and ``report`` on an
    argparse subparsers object."""
    p = subparsers.add_parser("bake", help="bake a .blend camera view with every filter mode (needs bpy)")
    _bake_arguments(p)
    p.set_defaults(func=run_bake)
    d = subparsers.add_parser("demo", help="the paper's checkerboard scene, baked with every mode (needs bpy)")
    d.add_argument("--out", default=DEMO_DEFAULT_OUT, help=f"output folder (default: ./{DEMO_DEFAULT_OUT})")
    d.add_argument("--size", type=int, default=600, help="image width and height (default 600)")
    d.add_argument("--texture", type=int, default=1024, help="checkerboard size (default 1024)")
    d.add_argument("--modes", default="all", help="comma-separated modes or 'all' (default)")
    d.add_argument("--threads", type=int, default=0, help="worker threads, 0 = all cores")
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


def run_bake(args) -> int:
    if not (args.image or args.image_file):
        raise writer.BakeError("give the texture: --image NAME (an image in the .blend) or --image-file PATH")
    options, modes, wrap, uv_map = _bake_options(args)  # bad options fail before Blender loads
    bpy = _import_bpy()
    from . import bake

    if args.blend:
        path = Path(args.blend)
        if not path.is_file():
            raise writer.BakeError(f"no such .blend file: {args.blend}")
        bpy.ops.wm.open_mainfile(filepath=str(path.resolve()))
    scene = bpy.context.scene
    if args.scene:
        scene = bpy.data.scenes.get(args.scene)
        if scene is None:
            raise writer.BakeError(f"no scene named {args.scene!r}")
    objects = [o.strip() for o in args.objects.split(",") if o.strip()] if args.objects else None
    res = bake.bake_scene(
        scene, out=args.out, image=args.image, image_file=args.image_file, colorspace=args.colorspace,
        modes=modes, frames=args.frames, camera=args.camera, objects=objects, uv_map=uv_map, options=options,
        wrap=wrap, timing=not args.no_timing, progress=not args.quiet,
    )
    print(f"wrote {len(res.files)} files for {len(res.modes)} modes x {len(res.frames)} frames to {res.out}")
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
                  f"other {100 * d['other'] / n:.1f}%" + (f" ({others})" if others else "")]
    return "\n".join(lines) + "\n"


def run_demo(args) -> int:
    import time

    t0 = time.perf_counter()
    _import_bpy()
    from . import bake, scenes

    scene = scenes.checkerboard(size=args.size, texture=args.texture)
    out = Path(args.out)
    if args.save_blend:
        import bpy

        out.mkdir(parents=True, exist_ok=True)
        bpy.ops.wm.save_as_mainfile(filepath=str((out / "checkerboard.blend").resolve()), compress=True)
    modes = writer.check_modes(args.modes)
    if "reference" not in modes:
        modes.append("reference")
    res = bake.bake_scene(scene, out=out, image="checkerboard", modes=modes, threads=args.threads,
                          progress=not args.quiet)
    table = summary_table(res)
    head = (f"ffmip demo: the paper's checkerboard ({args.texture}x{args.texture}, 16x16 squares) on a plane "
            f"seen at a grazing angle, {args.size}x{args.size} pixels\n\n")
    io.atomic_write(out / "summary.txt", (head + table).encode())
    print(head + table, end="")
    print(f"\nimages, stats.json per mode and summary.txt in {out}/ ({time.perf_counter() - t0:.1f} s in all)")
    return 0


def main(argv=None) -> int:
    """Entry point of ``blender -c ffmip ...``: ``bake``, ``demo``, ``report``, ..."""
    parser = argparse.ArgumentParser(prog="blender -b [FILE] -c ffmip", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    add_commands(sub)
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
