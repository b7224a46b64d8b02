"""Instructions per pixel of each filter mode, counted by valgrind's callgrind.

Instruction counts repeat exactly for the same binary and input, whatever else
the machine is doing, so they show what a code change costs where timings on a
shared machine wander. Each mode runs once and three times over the same batch
in a child process under callgrind; the difference over two runs is the
per-pixel cost, without start-up, table building and the running sums' build.
The batch is one of ffmip.synthetic.standard_sets on a --size x --size RGBA
checkerboard: by default the grazing plane's footprints, taken evenly across
the plane, from the near pixels to the horizon's needles; --set isotropic,
aniso_4 or aniso_16 takes --pixels of those rectangles instead. Both builds
read the same footprints and texels: this script makes them and hands them to
the child in files. --sums-budget sets this build's budget for the
reference's running sums (docs/memory.md), so a small texture counts the
sparser sums a larger one gets by default.

    python benchmarks/instruction_counts.py [--modes trilinear,ffm] [--pixels 20000] [--isa avx2]
        [--size 256] [--set grazing_plane] [--sums-budget BYTES] [--against 990891f]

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

import numpy as np

import revisions  # this folder is on sys.path when a script here runs
from ffmip import synthetic

SETS = ("grazing_plane", "isotropic", "aniso_4", "aniso_16")

CHILD = r"""
import sys, numpy as np, ffmip
if sys.argv[5] != "default":
    ffmip._native.set_reference_sums_budget(int(sys.argv[5]))
mip = ffmip.MipMap(np.load(sys.argv[2]))
q = np.load(sys.argv[3])
for _ in range(int(sys.argv[4])):
    ffmip.filter(mip, q, sys.argv[1], threads=1)
"""


def write_batch(folder: Path, size: int, footprint_set: str, pixels: int) -> tuple[Path, Path]:
    """The texture (a size x size RGBA checkerboard) and ``pixels`` footprints
    of ``footprint_set`` (SETS; the grazing plane's taken evenly across it),
    written as .npy files in ``folder``; returns their paths."""
    if footprint_set == "grazing_plane":
        quads, mask = synthetic.plane_view()
        q = quads[mask]
        q = q[:: max(1, len(q) // pixels)][:pixels]
    else:
        q = synthetic.standard_sets(size, n=pixels)[footprint_set]
    texture, footprints = folder / "texture.npy", folder / "footprints.npy"
    np.save(texture, synthetic.checkerboard(size))
    np.save(footprints, np.ascontiguousarray(q))
    return texture, footprints


def total_instructions(mode: str, batch: tuple[Path, Path], runs: int, out: Path, env: dict[str, str],
                       sums_budget: int | None = None) -> int:
    """Instructions of the child filtering the footprints of ``batch``
    (write_batch's files) ``runs`` times with ``mode``, with the build (and
    FFMIP_ISA) of environment ``env`` (revisions.child_env: a fixed hash
    seed, and OpenBLAS without worker threads, as callgrind counts every
    thread and idle BLAS workers spin, so the counts repeat exactly), and
    the reference's running sums given ``sums_budget`` bytes (None: the
    build's default)."""
    run = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c", CHILD, mode,
         str(batch[0]), str(batch[1]), str(runs), "default" if sums_budget is None else str(sums_budget)],
        capture_output=True, text=True, env=env,
    )
    if run.returncode != 0:
        raise RuntimeError(f"callgrind of {mode} failed ({run.returncode}):\n{run.stderr[-3000:]}")
    match = re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.M)
    if not match:
        raise RuntimeError(f"no instruction total in {out}")
    return int(match.group(1))


def per_pixel(mode: str, batch: tuple[Path, Path], pixels: int, env: dict[str, str], folder: Path,
              sums_budget: int | None = None) -> float:
    """Instructions per pixel of ``mode`` on ``batch`` (``pixels`` footprints):
    three runs less one over two runs' pixels, without start-up and table
    building."""
    once = total_instructions(mode, batch, 1, folder / f"{mode}.1", env, sums_budget)
    thrice = total_instructions(mode, batch, 3, folder / f"{mode}.3", env, sums_budget)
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
    ap.add_argument("--size", type=int, default=256, help="the checkerboard's side in texels (default 256)")
    ap.add_argument("--set", dest="footprint_set", choices=SETS, default="grazing_plane",
                    help="the footprints (ffmip.synthetic.standard_sets; default grazing_plane)")
    ap.add_argument("--sums-budget", type=int, metavar="BYTES",
                    help="this build's budget for the reference's running sums (RowPrefix::budget), to count "
                         "the sparser sums of larger textures on this one")
    ap.add_argument("--isa", help="run the installed build under FFMIP_ISA=ISA (baseline, avx2; not avx512)")
    ap.add_argument("--against", metavar="REV", help="count the build of commit REV too, side by side")
    args = ap.parse_args(argv)
    if not shutil.which("valgrind"):
        print("valgrind is not on PATH", file=sys.stderr)
        return 2
    builds = {}
    if args.against:
        builds[revisions.resolve(args.against)[:9]] = revisions.child_env(revisions.install(args.against))
    others = set(builds)
    this = revisions.child_env(isa=args.isa)
    revisions.require_isa(this, args.isa)
    builds["this build" + (f" ({args.isa})" if args.isa else "")] = this
    with tempfile.TemporaryDirectory() as tmp:
        batch = write_batch(Path(tmp), args.size, args.footprint_set, args.pixels)
        pixels = len(np.load(batch[1], mmap_mode="r"))
        counts = {b: {mode: per_pixel(mode, batch, pixels, env, Path(tmp), None if b in others else args.sums_budget)
                      for mode in args.modes.split(",")}
                  for b, env in builds.items()}
    print(table(counts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
