"""Instructions per pixel of each filter mode, counted by valgrind's callgrind.

Instruction counts repeat exactly for the same binary and input, whatever else
the machine is doing, so they show what a code change costs where timings on a
shared machine wander. Each mode runs once and three times over the same batch
(grazing-plane footprints on a 256 x 256 checkerboard, taken evenly across
the plane, from the near pixels to the horizon's needles) in a child process under
callgrind; the difference over two runs is the per-pixel cost, without start-up
and table building.

    python benchmarks/instruction_counts.py [--modes trilinear,ffm] [--pixels 20000]

Needs valgrind on PATH.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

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


def total_instructions(mode: str, pixels: int, runs: int, out: Path) -> int:
    # A fixed hash seed, and OpenBLAS without worker threads (callgrind counts
    # every thread, and idle BLAS workers spin), so the counts repeat exactly.
    subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c", CHILD, mode,
         str(pixels), str(runs)],
        check=True, capture_output=True, env={**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"},
    )
    match = re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.M)
    if not match:
        raise RuntimeError(f"no instruction total in {out}")
    return int(match.group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="nearest,trilinear,footprint_assembly,ffm,ffm_adaptive,ffm_exact,ewa")
    ap.add_argument("--pixels", type=int, default=20000)
    args = ap.parse_args()
    if not shutil.which("valgrind"):
        print("valgrind is not on PATH", file=sys.stderr)
        return 2
    print("| mode | instructions / pixel |\n|---|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for mode in args.modes.split(","):
            once = total_instructions(mode, args.pixels, 1, Path(tmp) / f"{mode}.1")
            thrice = total_instructions(mode, args.pixels, 3, Path(tmp) / f"{mode}.3")
            print(f"| {mode} | {(thrice - once) / (2 * args.pixels):.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
