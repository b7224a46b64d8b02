"""Instructions per pixel of each filter mode, counted by valgrind's callgrind.

Instruction counts repeat exactly for the same binary and input, whatever else
the machine is doing, so they show what a code change costs where timings on a
shared machine wander. Each mode runs once and three times over the same batch
(grazing-plane footprints on a 256 x 256 checkerboard, taken evenly across
the plane, from the near pixels to the horizon's needles) in a child process under
callgrind; the difference over two runs is the per-pixel cost, without start-up
and table building.

    python benchmarks/instruction_counts.py [--modes trilinear,ffm] [--pixels 20000] [--isa avx2]
        [--against 990891f]

--isa forces the installed build's kernels (FFMIP_ISA). --against REV counts
the build of commit REV too (benchmarks/revisions.py builds and installs it
once) and prints both counts side by side, with REV's over this build's.

Needs valgrind on PATH. valgrind does not run AVX-512 instructions (its CPUID
leaves them out), so under it a build picks at most avx2, and --isa avx512
fails.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import revisions  # this folder is on sys.path when a script here runs

CHILD = r"""
import sys, numpy as np, ffmip
from ffmip import synthetic
mip = ffmip.MipMap(synthetic.checkerboard(256))
quads, mask = synthetic.plane_view()
q = quads[mask]
q = np.ascontiguousarray(q[:: max(1, len(q) // int(sys.argv[2]))][: int(sys.argv[2])])
for _ in range(int(sys.argv[3])):
    ffmip.filter(mip, q, sys.argv[1], threads=1)
"""


def total_instructions(mode: str, pixels: int, runs: int, out: Path, env: dict[str, str]) -> int:
    """Instructions of the child filtering ``pixels`` footprints ``runs``
    times with ``mode``, with the build (and FFMIP_ISA) of environment
    ``env`` (revisions.child_env: a fixed hash seed, and OpenBLAS without
    worker threads, as callgrind counts every thread and idle BLAS workers
    spin, so the counts repeat exactly)."""
    run = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c", CHILD, mode,
         str(pixels), str(runs)],
        capture_output=True, text=True, env=env,
    )
    if run.returncode != 0:
        raise RuntimeError(f"callgrind of {mode} failed ({run.returncode}):\n{run.stderr[-3000:]}")
    match = re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.M)
    if not match:
        raise RuntimeError(f"no instruction total in {out}")
    return int(match.group(1))


def per_pixel(mode: str, pixels: int, env: dict[str, str], folder: Path) -> float:
    """Instructions per pixel of ``mode``: three runs less one over two runs'
    pixels, without start-up and table building."""
    once = total_instructions(mode, pixels, 1, folder / f"{mode}.1", env)
    thrice = total_instructions(mode, pixels, 3, folder / f"{mode}.3", env)
    return (thrice - once) / (2 * pixels)


def table(counts: dict[str, dict[str, float]]) -> str:
    """Markdown: a row per mode of ``counts[build][mode]`` (instructions per
    pixel), a column per build; with two builds, the first's over the second's."""
    builds = list(counts)
    ratio = [f"{builds[0]} / {builds[1]}"] if len(builds) == 2 else []
    lines = ["| mode | " + " | ".join([f"instructions / pixel, {b}" for b in builds] + ratio) + " |",
             "|---|" + "---:|" * (len(builds) + len(ratio))]
    for mode in counts[builds[0]]:
        cells = [f"{counts[b][mode]:.0f}" for b in builds]
        if ratio:
            cells.append(f"{counts[builds[0]][mode] / counts[builds[1]][mode]:.2f}")
        lines.append(f"| {mode} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes",
                    default="nearest,bilinear,trilinear,footprint_assembly,ffm,ffm_adaptive,ffm_exact,ewa,reference")
    ap.add_argument("--pixels", type=int, default=20000)
    ap.add_argument("--isa", help="run the installed build under FFMIP_ISA=ISA (baseline, avx2; not avx512)")
    ap.add_argument("--against", metavar="REV", help="count the build of commit REV too, side by side")
    args = ap.parse_args(argv)
    if not shutil.which("valgrind"):
        print("valgrind is not on PATH", file=sys.stderr)
        return 2
    builds = {}
    if args.against:
        builds[revisions.resolve(args.against)[:9]] = revisions.child_env(revisions.install(args.against))
    this = revisions.child_env(isa=args.isa)
    revisions.require_isa(this, args.isa)
    builds["this build" + (f" ({args.isa})" if args.isa else "")] = this
    with tempfile.TemporaryDirectory() as tmp:
        counts = {b: {mode: per_pixel(mode, args.pixels, env, Path(tmp)) for mode in args.modes.split(",")}
                  for b, env in builds.items()}
    print(table(counts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
