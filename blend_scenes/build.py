"""Builds the test scenes as .blend files.

    python blend_scenes/build.py [--out blend_scenes/out] [--only NAME[,NAME]] [--size N]

Needs the bpy module (pip install bpy) or Blender itself:

    blender -b --python blend_scenes/build.py -- --out blend_scenes/out

The builders live in ``ffmip.blender.scenes`` (so the demo and the tests use
the same ones); this script only saves what they build, images packed, one
file per scene. The files are not committed (the map scene packs a 2048 x 2048
float texture): build them with this command.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
    import bpy

    from ffmip.blender import scenes

    p = argparse.ArgumentParser(prog="blend_scenes/build.py", description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(Path(__file__).parent / "out"), help="folder for the .blend files")
    p.add_argument("--only", help=f"comma-separated scenes: {','.join(scenes.BUILDERS)}")
    p.add_argument("--size", type=int, help="render size override (square), for quick builds")
    args = p.parse_args(argv)
    names = args.only.split(",") if args.only else list(scenes.BUILDERS)
    bad = [n for n in names if n not in scenes.BUILDERS]
    if bad:
        p.error(f"unknown scene(s) {', '.join(bad)}; choose from {', '.join(scenes.BUILDERS)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        kwargs = {"size": args.size} if args.size else {}
        scenes.BUILDERS[name](**kwargs)
        for img in bpy.data.images:
            if img.packed_file is None and img.source == "GENERATED":
                img.pack()
        path = out / f"{name}.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(path.resolve()), compress=True)
        print(f"{path}  (bake: --image {scenes.IMAGES[name]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
