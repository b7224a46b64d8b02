"""The table cache under misuse: tables freed while filters run. Each case
that could crash or hang runs in a subprocess with a timeout, so that it fails
the test instead of killing or stalling pytest."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

UNIT = Path(__file__).resolve().parent


def _python(code: str, timeout: float, cwd=None, **env_extra) -> subprocess.CompletedProcess:
    """Runs ``code`` in a fresh interpreter that imports tests/unit's helpers;
    a crash or a hang (past ``timeout`` seconds) fails the calling test."""
    env = dict(os.environ, **env_extra)
    try:
        run = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {str(UNIT)!r})\n" + code],
                             cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"hung: no result within {timeout} s; stderr: {(e.stderr or b'')[-2000:]!r}")
    assert run.returncode == 0, f"exit status {run.returncode}; stderr: {run.stderr[-2000:]}"
    return run


def _last_json(run: subprocess.CompletedProcess) -> dict:
    return json.loads(run.stdout.splitlines()[-1])


# ---- Freeing tables while filters run ------------------------------------------------

CLEAR_WHILE_FILTERING = """
import json, threading, numpy as np, ffmip
from helpers import parallelograms, random_texture
ffmip.set_cache_directory(None)  # memory only: every clear makes the next batch build again
mip = ffmip.MipMap(random_texture(128, 128, 3))
quads = parallelograms(800, 128, 128, size=(2, 40), aspect=(1, 16))
# (M = 64 integer is left out: its five tables take a second to build, each batch)
cases = [dict(mode="ffm", M=32, snapping="midpoint"), dict(mode="ffm", M=32, snapping="integer"),
         dict(mode="ffm", M=64, snapping="midpoint"), dict(mode="ffm_adaptive", M=64, snapping="midpoint")]
expected = [ffmip.filter(mip, quads, **c).colors for c in cases]
stop, clears, differ = threading.Event(), [0], []
def clear():
    while not stop.is_set():
        ffmip.clear_table_memory()
        clears[0] += 1
def run(reps):
    for _ in range(reps):
        for c, want in zip(cases, expected):
            if not np.array_equal(ffmip.filter(mip, quads, **c).colors, want):
                differ.append(c)
filters = [threading.Thread(target=run, args=(2,)) for _ in range(2)]
clearer = threading.Thread(target=clear)
clearer.start()
for t in filters: t.start()
for t in filters: t.join()
stop.set()
clearer.join()
print(json.dumps({"clears": clears[0], "differ": differ, "built": ffmip.table_cache_stats()["built"]}))
"""


def test_clearing_table_memory_while_filters_run_frees_nothing_in_use():
    """Two threads filter ffm (M = 32 with both snappings, M = 64) and
    ffm_adaptive while a third clears the table memory as fast as it can; every result
    equals the undisturbed one."""
    out = _last_json(_python(CLEAR_WHILE_FILTERING, timeout=300))
    assert out["differ"] == []
    # the clears really landed between batches: tables were built again
    assert out["clears"] > 100 and out["built"] > 2 * 4, out
