"""How two threads compare with one: wall time and CPU time per mode and set.

For each mode and footprint set the calls alternate between one thread and
two, and the script prints the medians: the speed-up (one thread's wall time
over two threads') and the CPU-time ratio (two threads' process CPU time over
one thread's). A CPU-time ratio near 1 means the two threads do the same work
as one; above 1, they slow each other down (cache lines passing between the
cores, shared caches). What the speed-up loses beyond that is time a thread
waits: for the second thread to wake, or for the other to finish. A second
table times calls of growing size, where that wait shows as a fixed cost.

    python benchmarks/threads.py [--footprints 20000] [--repeats 15]

Needs at least two cores.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # idle BLAS workers spin on the other core

import numpy as np

import ffmip
from ffmip import synthetic

MODES = [("trilinear", {}), ("ffm", {"M": 16}), ("ffm_exact", {"M": 16})]


def alternate(mip, quads, mode, kw, repeats):
    """Median wall and CPU seconds of calls on one and on two threads, taken in turn."""
    wall = {1: [], 2: []}
    cpu = {1: [], 2: []}
    ffmip.filter(mip, quads[:64], mode, **kw)  # builds the tables and the pyramid
    for _ in range(repeats):
        for threads in (1, 2):
            w0, c0 = time.perf_counter(), time.process_time()
            ffmip.filter(mip, quads, mode, threads=threads, **kw)
            wall[threads].append(time.perf_counter() - w0)
            cpu[threads].append(time.process_time() - c0)
    med = lambda v: float(np.median(v))  # noqa: E731
    return {t: (med(wall[t]), med(cpu[t])) for t in (1, 2)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--footprints", type=int, default=20000, help="footprints per random set")
    ap.add_argument("--repeats", type=int, default=15, help="calls per thread count (median reported)")
    args = ap.parse_args()
    if (os.cpu_count() or 1) < 2:
        print("needs at least two cores", file=sys.stderr)
        return 2

    mip = ffmip.MipMap(synthetic.value_noise(1024))
    sets = synthetic.standard_sets(1024, n=args.footprints)
    print(f"# ffmip {ffmip.__version__}: two threads against one (value noise 1024², medians of {args.repeats})\n")
    print("| mode | set | ns/px 1 thread | ns/px 2 threads | speed-up | CPU time 2 threads / 1 |")
    print("|---|---|---:|---:|---:|---:|")
    for mode, kw in MODES:
        for name, quads in sets.items():
            r = alternate(mip, quads, mode, kw, args.repeats)
            (w1, c1), (w2, c2) = r[1], r[2]
            n = len(quads)
            print(f"| {mode} | {name} | {w1 / n * 1e9:.1f} | {w2 / n * 1e9:.1f} | {w1 / w2:.2f}x | {c2 / c1:.2f} |")

    # Calls of growing size: two threads' time minus half of one thread's is
    # what a call pays for having a second thread, beyond the work it shares.
    # Small calls run on fewer workers (filter.cpp's pixels_per_worker).
    plane = sets["grazing_plane"]
    print("\nCalls on the first n grazing-plane footprints:\n")
    print("| mode | n | ms 1 thread | ms 2 threads | speed-up | 2 threads - half of 1 (us) |")
    print("|---|---:|---:|---:|---:|---:|")
    for mode in ("trilinear", "ffm", "reference"):
        for n in (512, 2048, 8192, 32768):
            r = alternate(mip, plane[:n], mode, {}, args.repeats)
            w1, w2 = r[1][0], r[2][0]
            print(f"| {mode} | {n:,} | {w1 * 1e3:.3f} | {w2 * 1e3:.3f} | {w1 / w2:.2f}x | {(w2 - w1 / 2) * 1e6:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
