"""What transparent huge pages for the MIP levels are worth: ns/pixel with and without.

The core allocates every level of 2 MiB or more on 2 MiB pages where Linux
allows it (`addon/native/huge_pages.h`). This script times the same calls in
child processes that alternate between huge pages allowed and huge pages
switched off for the whole process (prctl PR_SET_THP_DISABLE), on a random
RGBA float texture large enough for the TLB to matter, and prints the medians
and their ratio (time with huge pages over time without), measured in one run.

    python benchmarks/huge_pages.py [--size 4096] [--footprints 20000] [--rounds 3]

Linux only; where THP is "never", both columns measure the same thing.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

MODES = [("trilinear", {}), ("ffm", {"M": 16}), ("ffm_exact", {"M": 16})]
SETS = ("isotropic", "aniso_16", "grazing_plane")

CHILD = r"""
import ctypes, json, os, sys, time
PR_SET_THP_DISABLE = 41
if sys.argv[1] == "off" and ctypes.CDLL(None, use_errno=True).prctl(PR_SET_THP_DISABLE, 1, 0, 0, 0) != 0:
    raise OSError(ctypes.get_errno(), "prctl(PR_SET_THP_DISABLE) failed")
os.environ["OPENBLAS_NUM_THREADS"] = "1"
import numpy as np, ffmip
from ffmip import synthetic
size, n, repeats = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
modes, sets = json.loads(sys.argv[5]), json.loads(sys.argv[6])
mip = ffmip.MipMap(np.random.default_rng(1).random((size, size, 4), dtype=np.float32))
quads = synthetic.standard_sets(size, n=n)
out = {}
for mode, kw in modes:
    for name in sets:
        q = quads[name]
        ffmip.filter(mip, q[:64], mode, **kw)  # the pyramid and the tables
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            ffmip.filter(mip, q, mode, threads=1, **kw)
            times.append(time.perf_counter() - t)
        out[f"{mode} {name}"] = float(np.median(times)) / len(q) * 1e9
status = open("/proc/self/smaps_rollup").read().split("AnonHugePages:")[1].split()[0]
print(json.dumps({"ns": out, "huge_kib": int(status)}))
"""


def thp_mode() -> str:
    try:
        text = Path("/sys/kernel/mm/transparent_hugepage/enabled").read_text()
    except OSError:
        return "unknown"
    return text[text.index("[") + 1 : text.index("]")] if "[" in text else text.strip()


def child(thp: str, args) -> dict:
    run = subprocess.run(
        [sys.executable, "-c", CHILD, thp, str(args.size), str(args.footprints), str(args.repeats),
         json.dumps(MODES), json.dumps(SETS)],
        capture_output=True, text=True, check=True,
    )
    return json.loads(run.stdout)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=4096, help="texture side in texels")
    ap.add_argument("--footprints", type=int, default=20000, help="footprints per random set")
    ap.add_argument("--repeats", type=int, default=7, help="calls per child and mode (median)")
    ap.add_argument("--rounds", type=int, default=3, help="child pairs, huge pages on then off")
    args = ap.parse_args()
    if not sys.platform.startswith("linux"):
        print("huge pages are only requested on Linux", file=sys.stderr)
        return 2

    runs = {"on": [], "off": []}
    for _ in range(args.rounds):
        for thp in ("on", "off"):
            runs[thp].append(child(thp, args))
    keys = list(runs["on"][0]["ns"])

    def median(thp, key):
        values = sorted(r["ns"][key] for r in runs[thp])
        return values[len(values) // 2]

    print(f"# ffmip: MIP levels on huge pages or not ({args.size}² RGBA float, one thread, "
          f"medians over {args.rounds} child pairs of {args.repeats} calls; THP mode: {thp_mode()})\n")
    print(f"Huge pages mapped per child: on {runs['on'][0]['huge_kib'] // 1024} MiB, "
          f"off {runs['off'][0]['huge_kib'] // 1024} MiB\n")
    print("| mode | set | ns/px huge pages | ns/px 4 KiB pages | huge / 4 KiB |")
    print("|---|---|---:|---:|---:|")
    for key in keys:
        on, off = median("on", key), median("off", key)
        mode, name = key.split(" ")
        print(f"| {mode} | {name} | {on:.1f} | {off:.1f} | {on / off:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
