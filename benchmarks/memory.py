"""Peak memory of each mode: what the texture, its MipMap and one filter call cost.

Each mode runs in a process of its own, which makes a random size x size
texture (float32, `--channels` channels), wraps it in a MipMap and filters
`--pixels`^2 footprints that tile the texture (so every row and column is
reached, as a ground plane's pixels reach them). The table gives, in MiB, the
process's peak resident memory (Linux's VmHWM) after each step, and
what the MipMap and the filter call added to the peak:

    python benchmarks/memory.py                      # 4096^2 RGBA, every mode
    python benchmarks/memory.py --size 8192 --modes reference,ffm

docs/memory.md explains the figures.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys

import numpy as np


def peak_mib() -> float:
    """This process's peak resident memory so far, in MiB: /proc/self/status's
    VmHWM, the peak of the program's own memory. getrusage's ru_maxrss (the
    fallback, where there is no /proc) starts a child at the resident size its
    parent had when it forked, which exec keeps: under a large parent, such as
    a test runner, it hides what the child itself grew to."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024  # kB
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def tiling_quads(pixels: int) -> np.ndarray:
    """pixels^2 footprints, (pixels^2, 4, 2) UV corners, tiling [0, 1]^2 counter-clockwise."""
    edges = np.linspace(0.0, 1.0, pixels + 1)
    u0, v0 = np.meshgrid(edges[:-1], edges[:-1])
    u1, v1 = np.meshgrid(edges[1:], edges[1:])
    corners = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
    return np.stack([np.stack([u.ravel(), v.ravel()], 1) for u, v in corners], 1)


def child(mode: str, size: int, channels: int, pixels: int) -> dict:
    """One mode's peaks, measured in this process (run it fresh)."""
    import ffmip

    quads = tiling_quads(pixels)
    start = peak_mib()
    texels = np.random.default_rng(0).random((size, size, channels), dtype=np.float32)
    with_texture = peak_mib()
    mip = ffmip.MipMap(texels)
    with_mipmap = peak_mib()
    ffmip.filter(mip, quads, mode)
    return {"mode": mode, "start": start, "texture": with_texture, "mipmap": with_mipmap, "filter": peak_mib()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=4096, help="texture size in texels a side (default 4096)")
    parser.add_argument("--channels", type=int, default=4, choices=(1, 2, 3, 4), help="channels (default 4)")
    parser.add_argument("--pixels", type=int, default=64, help="footprints a side (default 64)")
    parser.add_argument("--modes", default="", help="comma-separated modes (default: every mode)")
    parser.add_argument("--child", default="", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.size, args.channels, args.pixels)))
        return 0

    import ffmip

    modes = [m for m in args.modes.split(",") if m] or list(ffmip.MODES)
    input_mib = args.size * args.size * args.channels * 4 / 2**20
    print(f"texture {args.size}x{args.size}x{args.channels} float32: {input_mib:.0f} MiB; "
          f"{args.pixels}x{args.pixels} footprints tiling it; peak resident MiB")
    print(f"{'mode':<20}{'texture':>9}{'+MipMap':>9}{'+filter':>9}{'peak':>9}{'peak/input':>12}")
    for mode in modes:
        run = subprocess.run([sys.executable, __file__, "--child", mode, "--size", str(args.size),
                              "--channels", str(args.channels), "--pixels", str(args.pixels)],
                             capture_output=True, text=True, check=True)
        r = json.loads(run.stdout)
        print(f"{mode:<20}{r['texture']:9.0f}{r['mipmap'] - r['texture']:9.0f}{r['filter'] - r['mipmap']:9.0f}"
              f"{r['filter']:9.0f}{r['filter'] / input_mib:12.2f}")
    # FFM's weight tables, one per window shape, held by the table cache for
    # the process (their peak is in the ffm rows above).
    opt = ffmip.FilterOptions()
    shapes = ffmip._native.window_shapes(opt.M)
    table_mib = sum(ffmip.tables.table_weights(opt.M, opt.snapping, a, b, precision).nbytes
                    for a, b in shapes for precision in ("float", "byte")) / 2**20
    print(f"ffm's tables at M = {opt.M}, {opt.snapping} snapping ({len(shapes)} window shapes, "
          f"float and byte weights): {table_mib:.1f} MiB, whatever the texture")
    return 0


if __name__ == "__main__":
    sys.exit(main())
