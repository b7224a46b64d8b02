"""How two threads compare with one: wall time and CPU time per mode and set.

For each mode and footprint set the calls alternate between one thread and
two, and the script prints the medians: the speed-up (one thread's wall time
over two threads'), with the worker threads polling for the next call between
calls (ffmip.worker_spin(), the default) and with them sleeping at once
(set_worker_spin(0)), and the CPU-time ratio (two threads' process CPU time
over one thread's, measured with sleeping workers: a polling worker's CPU time
would land in the calls that follow). A CPU-time ratio near 1 means the two
threads do the same work as one; above 1, they slow each other down (cache
lines passing between the cores, shared caches). What the speed-up loses
beyond that is time a thread waits: for the second thread to wake, or for the
other to finish. The last column is the machine's own ceiling for the same
work: two processes, each making the same one-thread calls at the same time
(started together at a barrier), against one process alone; it needs no pool
and shares nothing but the cores and their caches. A second table times calls
of growing size, where that wait shows as a fixed cost.

    python benchmarks/threads.py [--footprints 20000] [--repeats 15] [--size 1024] [--plane 600]
        [--call-sizes 512,1024,2048,4096,8192,32768]

Needs at least two cores.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # idle BLAS workers spin on the other core

import numpy as np

import ffmip
from ffmip import synthetic
from filter_modes import footprint_sets  # this folder is on sys.path when a script here runs

MODES = [("trilinear", {}), ("ffm", {"M": 16}), ("ffm_exact", {"M": 16})]
DEFAULT_SPIN = ffmip.worker_spin()


def alternate(mip, quads, mode, kw, repeats, spin, warm):
    """Median wall and CPU seconds of calls on one and on two threads, taken in
    turn, with the workers polling for `spin` seconds between calls. A
    two-thread call on `warm` (a large batch) comes first: it builds the tables
    and the pyramid, and with polling workers it leaves the worker polling, as
    in a run of calls where a large one came before."""
    ffmip.set_worker_spin(spin)
    time.sleep(2 * DEFAULT_SPIN)  # a worker still polling under the old setting stops
    wall = {1: [], 2: []}
    cpu = {1: [], 2: []}
    ffmip.filter(mip, warm, mode, threads=2, **kw)
    for _ in range(repeats):
        for threads in (1, 2):
            w0, c0 = time.perf_counter(), time.process_time()
            ffmip.filter(mip, quads, mode, threads=threads, **kw)
            wall[threads].append(time.perf_counter() - w0)
            cpu[threads].append(time.process_time() - c0)
    med = lambda v: float(np.median(v))  # noqa: E731
    return {t: (med(wall[t]), med(cpu[t])) for t in (1, 2)}


def solo_calls(size, footprints, plane, mode, kw, set_name, repeats, barrier, medians):
    """A child process's part of `processes_ceiling`: `repeats` one-thread
    calls, each started at `barrier` (None: alone); puts the median seconds of
    a call into the queue `medians`."""
    mip = ffmip.MipMap(synthetic.value_noise(size))
    quads = footprint_sets(size, footprints, plane)[set_name]
    ffmip.filter(mip, quads, mode, threads=1, **kw)  # builds the pyramid and the tables
    seconds = []
    for _ in range(repeats):
        if barrier is not None:
            barrier.wait()
        t = time.perf_counter()
        ffmip.filter(mip, quads, mode, threads=1, **kw)
        seconds.append(time.perf_counter() - t)
    medians.put(float(np.median(seconds)))


def processes_ceiling(args, mode, kw, set_name):
    """Two processes' throughput over one's (2 at most) for the same calls:
    one process alone, then two whose calls start together."""
    spawn = multiprocessing.get_context("spawn")  # a fork would copy this process's worker pool

    def run(n):
        barrier, medians = (spawn.Barrier(n) if n > 1 else None), spawn.Queue()
        children = [spawn.Process(target=solo_calls, args=(args.size, args.footprints, args.plane, mode, kw,
                                                            set_name, args.repeats, barrier, medians))
                    for _ in range(n)]
        for c in children:
            c.start()
        times = [medians.get() for _ in children]
        for c in children:
            c.join()
            if c.exitcode != 0:
                raise RuntimeError(f"a timing child exited with {c.exitcode}")
        return float(np.mean(times))

    return 2 * run(1) / run(2)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--footprints", type=int, default=20000, help="footprints per random set")
    ap.add_argument("--repeats", type=int, default=15, help="calls per thread count (median reported)")
    ap.add_argument("--size", type=int, default=1024, help="texture side in texels")
    ap.add_argument("--plane", type=int, default=600, help="grazing plane's side in pixels")
    ap.add_argument("--call-sizes", default="512,1024,2048,4096,8192,32768",
                    help="footprints per call in the second table, comma-separated")
    args = ap.parse_args()
    if (os.cpu_count() or 1) < 2:
        print("needs at least two cores", file=sys.stderr)
        return 2

    mip = ffmip.MipMap(synthetic.value_noise(args.size))
    sets = footprint_sets(args.size, args.footprints, args.plane)
    spin_ms = DEFAULT_SPIN * 1e3
    print(f"# ffmip {ffmip.__version__}: two threads against one (value noise {args.size}², medians of {args.repeats})\n")
    print(f"Workers poll {spin_ms:g} ms for the next call (the default), or sleep at once (spin 0).\n")
    print("| mode | set | ns/px 1 thread | ns/px 2 threads | speed-up | speed-up, spin 0 | CPU time 2 threads / 1, spin 0 "
          "| two processes / one |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for mode, kw in MODES:
        for name, quads in sets.items():
            polling = alternate(mip, quads, mode, kw, args.repeats, DEFAULT_SPIN, sets["grazing_plane"])
            sleeping = alternate(mip, quads, mode, kw, args.repeats, 0.0, sets["grazing_plane"])
            w1, w2 = polling[1][0], polling[2][0]
            (s1, c1), (s2, c2) = sleeping[1], sleeping[2]
            n = len(quads)
            ceiling = processes_ceiling(args, mode, kw, name)
            print(f"| {mode} | {name} | {w1 / n * 1e9:.1f} | {w2 / n * 1e9:.1f} | {w1 / w2:.2f}x | {s1 / s2:.2f}x "
                  f"| {c2 / c1:.2f} | {ceiling:.2f}x |")

    # Calls of growing size: two threads' time minus half of one thread's is
    # what a call pays for having a second thread, beyond the work it shares.
    # Small calls run on fewer workers (filter.cpp's pixels_per_worker), and
    # on fewer still while the workers sleep.
    plane = sets["grazing_plane"]
    print("\nCalls on the first n grazing-plane footprints:\n")
    print("| mode | n | ms 1 thread | ms 2 threads | speed-up | 2 threads - half of 1 (us) | speed-up, spin 0 | 2 threads - half of 1, spin 0 (us) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for mode in ("trilinear", "ffm", "reference"):
        for n in (int(v) for v in args.call_sizes.split(",")):
            r = alternate(mip, plane[:n], mode, {}, args.repeats, DEFAULT_SPIN, plane)
            w1, w2 = r[1][0], r[2][0]
            r0 = alternate(mip, plane[:n], mode, {}, args.repeats, 0.0, plane)
            s1, s2 = r0[1][0], r0[2][0]
            print(f"| {mode} | {n:,} | {w1 * 1e3:.3f} | {w2 * 1e3:.3f} | {w1 / w2:.2f}x | {(w2 - w1 / 2) * 1e6:.0f} "
                  f"| {s1 / s2:.2f}x | {(s2 - s1 / 2) * 1e6:.0f} |")
    ffmip.set_worker_spin(DEFAULT_SPIN)
    return 0


if __name__ == "__main__":
    sys.exit(main())
