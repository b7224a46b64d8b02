"""What splitting a bake into farm chunks costs: a 48-frame, four-mode bake
of the animation scene as one job, and as four 12-frame chunks run one after
the other (each a fresh process: start-up, opening the .blend, building the
MIP pyramid and loading tables again), then merged.

    python benchmarks/farm_overhead.py [--size 200] [--frames 48] [--chunks 4] [--repeats 3]

Prints, as a markdown table, the median wall time of each (seconds), their
ratio, and the overhead per chunk. Needs the bpy module.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODES = "trilinear,ffm,ffm_adaptive,ewa"


def _bake(blend: Path, frames: str, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ffmip", "bake", str(blend), "--image", "checkerboard", "--modes", MODES,
                    "--frames", frames, "--out", str(out), "--no-timing", "--quiet"], check=True,
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=200, help="image width and height (default 200)")
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--chunks", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    import bpy

    from ffmip import farm
    from ffmip.blender import scenes

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scenes.camera_animation(size=args.size, texture=1024, frames=args.frames)
        blend = tmp / "animation.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(blend))
        specs = farm.chunk_specs(list(range(1, args.frames + 1)), -(-args.frames // args.chunks))
        single, chunked = [], []
        for r in range(args.repeats):  # interleaved, so drift on the machine hits both alike
            single.append(_bake(blend, f"1-{args.frames}", tmp / f"single{r}"))
            t0 = time.perf_counter()
            out = tmp / f"chunked{r}"
            for spec in specs:
                _bake(blend, spec, out / farm.CHUNKS_DIR / spec)
            farm.merge_chunks(out, specs)
            chunked.append(time.perf_counter() - t0)
    s, c = statistics.median(single), statistics.median(chunked)
    print(f"{args.frames} frames, modes {MODES}, {args.size}x{args.size}, medians of {args.repeats} runs\n")
    print("| run | wall time s | against one job |")
    print("|---|---:|---:|")
    print(f"| one job | {s:.2f} | 1.00 |")
    print(f"| {len(specs)} chunks in a row, merged | {c:.2f} | {c / s:.2f} |")
    print(f"\nOverhead per chunk: {(c - s) / len(specs):.2f} s.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
