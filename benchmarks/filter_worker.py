"""Times ffmip.filter calls on behalf of another process, with whichever build
of ffmip this interpreter imports (the parent picks it with PYTHONPATH).

    python benchmarks/filter_worker.py FOLDER

FOLDER holds the inputs as .npy files: ``texture-<name>.npy`` (H, W, C)
float32 texels and ``set-<name>.npy`` (N, 4, 2) footprints. The worker first
writes one line describing its build, then answers each request line on
stdin with one line on stdout, all JSON:

    -> {"version": "0.9.0", "file": ".../ffmip/__init__.py", "isa": "avx2" or null}
    <- {"texture": "checkerboard", "set": "aniso_4", "mode": "ffm", "options": {"M": 16},
        "threads": 1, "pixels": 64 (optional: the first pixels only)}
    -> {"seconds": 0.0123}

A texture's MipMap is built at its first request and kept. The worker
imports nothing from this repository but ffmip, so it runs with builds of any
revision that has ffmip.MipMap and ffmip.filter.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # idle BLAS workers spin on the other core

import numpy as np  # noqa: E402

import ffmip  # noqa: E402


def main(folder: str) -> int:
    # The protocol owns stdout: anything the build prints goes to stderr.
    reply = os.fdopen(os.dup(sys.stdout.fileno()), "w", buffering=1)
    sys.stdout = sys.stderr
    isa = getattr(ffmip, "isa", None)
    reply.write(json.dumps({"version": ffmip.__version__, "file": ffmip.__file__,
                            "isa": isa() if isa else None}) + "\n")
    mips, sets = {}, {}
    for line in sys.stdin:
        req = json.loads(line)
        if req["texture"] not in mips:
            mips[req["texture"]] = ffmip.MipMap(np.load(Path(folder) / f"texture-{req['texture']}.npy"))
        if req["set"] not in sets:
            sets[req["set"]] = np.load(Path(folder) / f"set-{req['set']}.npy")
        quads = sets[req["set"]][: req.get("pixels")]
        t0 = time.perf_counter()
        ffmip.filter(mips[req["texture"]], quads, req["mode"], threads=req["threads"], **req["options"])
        reply.write(json.dumps({"seconds": time.perf_counter() - t0}) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
