"""fork() while the core is busy: a `multiprocessing` child forked while the
parent builds tables and filters in other threads (the fork start method, the
Linux default before Python 3.14) inherits no lock it cannot take, and builds
tables and filters by itself. Everything runs in a subprocess with a timeout,
so that a hung child fails the test instead of stalling pytest."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

UNIT = Path(__file__).resolve().parent

FORK_WHILE_BUSY = """
import json, multiprocessing, os, sys, threading, time, warnings
import numpy as np, ffmip
from ffmip import _native, tables
from helpers import parallelograms, random_texture
warnings.simplefilter("ignore", DeprecationWarning)  # 3.12+: "this process is multi-threaded"
ffmip.set_cache_directory(sys.argv[1] or None)
mip = ffmip.MipMap(random_texture(64, 64, 3))  # its pyramid is built below, before any fork
quads = parallelograms(400, 64, 64, size=(2, 30), aspect=(1, 8))
expected = ffmip.filter(mip, quads, mode="ffm", M=32).colors
busy = ffmip.MipMap(random_texture(64, 64, 3))
busy_quads = parallelograms(400, 64, 64, size=(2, 30), aspect=(1, 8), seed=1)

def child():
    # the parent's M = 32 tables may be gone (cleared) or half-built (by a thread the child lacks)
    r = ffmip.filter(mip, quads, mode="ffm", M=32)
    os._exit(0 if np.array_equal(r.colors, expected) else 3)

stop = threading.Event()
def build():  # one table that takes a while to build, again and again
    while not stop.is_set():
        ffmip.clear_table_memory()
        _native.table_weights(64, tables.SNAPPINGS["integer"], 2, 32, False, True)
def filter_():  # batches on the worker pool, their tables built as they run
    while not stop.is_set():
        ffmip.filter(busy, busy_quads, mode="ffm", M=32, snapping="integer")

context = multiprocessing.get_context("fork")
threads = [threading.Thread(target=build), threading.Thread(target=filter_)]
for t in threads: t.start()
children = []
for _ in range(24):
    p = context.Process(target=child)
    p.start()
    children.append(p)
    time.sleep(0.01)
stop.set()
for t in threads: t.join()
deadline = time.monotonic() + 60
codes = []
for p in children:
    p.join(max(0.1, deadline - time.monotonic()))
    codes.append(p.exitcode)
    if p.exitcode is None:
        p.kill()
        p.join()
print(json.dumps(codes))
"""


@pytest.mark.parametrize("disk", [False, True], ids=["memory-only", "disk-cache"])
def test_children_forked_while_tables_are_built_and_filters_run_can_filter(tmp_path, disk):
    """24 children, each forked while one parent thread builds the M = 64
    integer 2 x 32 table over and over and another filters; each child filters
    ffm M = 32 (building its tables) and exits 0 with the parent's result."""
    argv = [str(tmp_path / "cache") if disk else ""]
    try:
        run = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {str(UNIT)!r})\n" + FORK_WHILE_BUSY,
                              *argv], capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"the parent hung; stderr: {(e.stderr or b'')[-2000:]!r}")
    assert run.returncode == 0, run.stderr[-2000:]
    codes = json.loads(run.stdout.splitlines()[-1])
    # None: the child was still running 60 s after the last fork (hung); 3: a wrong result
    assert codes == [0] * 24, codes


FORK_DURING_PYRAMID = """
import json, os, threading, time, warnings
import numpy as np, ffmip
warnings.simplefilter("ignore", DeprecationWarning)  # 3.12+: "this process is multi-threaded"
texels = np.random.default_rng(0).random((2048, 2048, 4)).astype(np.float32)
quads = np.array([[[0.1, 0.1], [0.3, 0.1], [0.3, 0.3], [0.1, 0.3]], [[0.5, 0.5], [0.9, 0.6], [0.8, 0.9], [0.5, 0.7]]])
expected = ffmip.filter(ffmip.MipMap(texels), quads, mode="trilinear").colors
# Fork while the builder thread is inside the build: try shorter waits until the
# fork comes before the build's end (a quiet machine builds this in ~50 ms).
for wait in (0.02, 0.01, 0.005, 0.002, 0.001, 0.0):
    mip = ffmip.MipMap(texels)
    builder = threading.Thread(target=ffmip.filter, args=(mip, quads, "trilinear"))
    builder.start()
    time.sleep(wait)
    built_at_fork = mip.pyramid_built
    if not built_at_fork:
        break
    builder.join()
pid = os.fork()
if pid == 0:
    os._exit(0 if np.array_equal(ffmip.filter(mip, quads, mode="trilinear").colors, expected) else 3)
builder.join()
deadline = time.monotonic() + 60
while time.monotonic() < deadline:
    done, status = os.waitpid(pid, os.WNOHANG)
    if done:
        break
    time.sleep(0.05)
else:
    os.kill(pid, 9)
    os.waitpid(pid, 0)
    status = None
print(json.dumps({"built_at_fork": built_at_fork, "status": status}))
"""


def test_a_child_forked_while_a_pyramid_is_built_builds_it_again():
    """MipMap builds its pyramid under a BuildLock, which a fork() releases
    (its holder is not in the child), and the pyramid is computed whole from
    level 0, so the child filters such a MipMap correctly (a std::mutex held
    by the parent's builder made the child wait forever)."""
    try:
        run = subprocess.run([sys.executable, "-c", FORK_DURING_PYRAMID], capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"the parent hung; stderr: {(e.stderr or b'')[-2000:]!r}")
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout.splitlines()[-1])
    assert out == {"built_at_fork": False, "status": 0}, out  # None: the child hung; 3 << 8: a wrong result
