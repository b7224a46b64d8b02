"""What asking for texels ahead is worth: ns/pixel under each prefetch policy.

The block loop asks the memory system for a block's texels while it finishes
the block before (docs/decisions.md, "Texel prefetches"): by default only where
the block is scattered (its footprints far apart, or of different sizes), or
for every block, or never (ffmip._native.set_prefetch_policy, which changes
no result). This script times each mode on each set under the three policies
in turn, call by call in one process, and prints the medians and each
policy's time over "never"'s: below 1, asking paid. Before each call it reads
64 MiB, so that the call finds the texture out of the caches, as a batch much
larger than the caches finds most of it (a repeated small call would find its
texels cached by the call before, and asking would look worthless). The sets
are the standard ones of filter_modes.py on a value-noise texture, as
generated (neighbours close together, their sizes at random) and shuffled
(neighbours anywhere), and the grazing plane (an image's pixels in order);
--scenes adds scenes of the report (ffmip.report.scenes, with bpy), each with
its own texture: an image's pixels in order, as a bake filters them.

    python benchmarks/prefetch.py [--modes bilinear,trilinear,ffm,ffm_adaptive] [--footprints 20000]
        [--repeats 11] [--size 1024] [--plane 600] [--scenes map,tunnel,grazing_89,camera_animation]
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
from filter_modes import footprint_sets  # this folder is on sys.path when a script here runs

MODES = [("bilinear", {}), ("trilinear", {}), ("ffm", {"M": 16}), ("ffm_adaptive", {"M": 16})]
POLICIES = ("never", "always", "scattered")
EVICT = np.ones(64 << 20, np.uint8)  # read before each call: four times the last-level cache here


def sets_in_both_orders(size: int, footprints: int, plane: int) -> dict[str, np.ndarray]:
    """The standard sets as generated and shuffled (a fixed seed), and the
    grazing plane in image order."""
    rng = np.random.default_rng(1)
    generated = footprint_sets(size, footprints, plane)
    sets = {}
    for name, quads in generated.items():
        sets[name] = np.ascontiguousarray(quads)
        if name != "grazing_plane":
            sets[f"{name} shuffled"] = np.ascontiguousarray(quads[rng.permutation(len(quads))])
    return sets


def medians(mip, quads, mode, kw, repeats) -> dict[str, float]:
    """Median ns/pixel of one-thread calls under each policy, the policies
    taken in turn for each repeat."""
    ffmip.filter(mip, quads, mode, threads=1, **kw)  # the tables and the pyramid
    seconds = {p: [] for p in POLICIES}
    for _ in range(repeats):
        for policy in POLICIES:
            ffmip._native.set_prefetch_policy(policy)
            EVICT.sum()
            t = time.perf_counter()
            ffmip.filter(mip, quads, mode, threads=1, **kw)
            seconds[policy].append(time.perf_counter() - t)
    return {p: float(np.median(s)) / len(quads) * 1e9 for p, s in seconds.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default=",".join(m for m, _ in MODES), help="comma-separated, of " + ", ".join(m for m, _ in MODES))
    ap.add_argument("--footprints", type=int, default=20000, help="footprints per standard set")
    ap.add_argument("--repeats", type=int, default=11, help="calls per policy (median)")
    ap.add_argument("--size", type=int, default=1024, help="texture side in texels")
    ap.add_argument("--plane", type=int, default=600, help="grazing plane's side in pixels")
    ap.add_argument("--scenes", default="", help="comma-separated report scenes to add (needs bpy)")
    args = ap.parse_args(argv)
    mip = ffmip.MipMap(synthetic.value_noise(args.size))
    inputs = [(name, mip, quads) for name, quads in sets_in_both_orders(args.size, args.footprints, args.plane).items()]
    if args.scenes:
        from ffmip.report import scenes as report_scenes

        built = report_scenes.build(False, args.scenes.split(","), [], lambda message: None).scenes
        inputs += [(f"scene {s.key}", s.mip, s.quads) for s in built]
    before = ffmip._native.prefetch_policy()
    print(f"### ffmip {ffmip.__version__}: texel prefetch policies (value noise {args.size}², one thread, "
          f"medians of {args.repeats}, kernels {ffmip.isa()})\n")
    print("| mode | set | ns/px never | ns/px always | ns/px scattered (default) | always / never "
          "| scattered / never |")
    print("|---|---|---:|---:|---:|---:|---:|")
    try:
        for mode, kw in [(m, kw) for m, kw in MODES if m in args.modes.split(",")]:
            for name, texture, quads in inputs:
                ns = medians(texture, quads, mode, kw, args.repeats)
                print(f"| {mode} | {name} | {ns['never']:.1f} | {ns['always']:.1f} | {ns['scattered']:.1f} "
                      f"| {ns['always'] / ns['never']:.2f} | {ns['scattered'] / ns['never']:.2f} |", flush=True)
    finally:
        ffmip._native.set_prefetch_policy(before)
    return 0


if __name__ == "__main__":
    sys.exit(main())
