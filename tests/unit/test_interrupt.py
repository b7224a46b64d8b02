"""Ctrl-C stops a long native call: a signal whose Python handler raises
(SIGINT's KeyboardInterrupt) stops `ffmip.filter` and the other native entry
points within a poll interval, with the GIL released meanwhile; the call
raises that exception and returns nothing, and the next call gets the bits of
one never interrupted. Each scenario runs in a child process, so that a
signal arriving late can never land in the test runner."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import default_sigint

UNIT = str(Path(__file__).resolve().parent)

# A batch of footprints 1,000 UV wide on a 1024^2 texture: the reference walks
# each one's perimeter, about 8 million texel edges, and supersample takes n^2
# bilinear samples. `long_batch` returns one that runs far past the deadline.
PRELUDE = r"""
import json, os, signal, sys, threading, time
import numpy as np
import ffmip
sys.path.insert(0, UNIT)
from helpers import random_texture, same_bits

def long_batch(n, size, seed=1):
    c = np.random.default_rng(seed).uniform(0, 1, (n, 1, 2))
    return c + np.array([[-1, -1], [1, -1.1], [1.2, 1], [-1, 1]]) * size / 2

def alarm_raises(seconds):
    # A handler that raises, as SIGINT's default one does, on a kernel timer.
    def handler(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)
"""

SIGINT_CHILD = PRELUDE + r"""
mode, options, pixels = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3])
mip = ffmip.MipMap(random_texture(1024, 1024, 4))
q = long_batch(pixels, 1000.0)
t = time.perf_counter()
ffmip.filter(mip, q[:4], mode, threads=1, **options)
estimate = (time.perf_counter() - t) / 4 * len(q) / 2
print("ready", estimate, flush=True)
try:
    ffmip.filter(mip, q, mode, threads=2, **options)
except KeyboardInterrupt:
    # CLOCK_MONOTONIC is one clock for every process: the parent reads it too.
    print("stopped", time.monotonic(), flush=True)
    raise
print("finished", flush=True)
"""

# Seconds the call may run on from SIGINT: a few poll intervals, with room for a
# loaded machine's scheduling.
DEADLINE = 2.0
# Seconds the child may take from SIGINT to its exit (the interpreter's
# shutdown included): only a hang exceeds it.
EXIT_DEADLINE = 30.0


@pytest.mark.parametrize("mode,options,pixels", [("reference", {}, 20_000),
                                                ("supersample", {"supersample": 256}, 200_000)])
def test_sigint_stops_a_long_filter_within_the_deadline(mode, options, pixels):
    child = subprocess.Popen([sys.executable, "-c", f"UNIT = {UNIT!r}\n" + SIGINT_CHILD, mode, json.dumps(options),
                              str(pixels)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    try:
        line = child.stdout.readline().split()
        assert line and line[0] == "ready", child.communicate(timeout=60)
        # Uninterrupted, the batch would run on two threads for `estimate` seconds.
        assert float(line[1]) > 10 * DEADLINE
        time.sleep(1.0)
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
        exited = time.monotonic() - sent
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert "finished" not in out
    assert "KeyboardInterrupt" in err and child.returncode == -signal.SIGINT, err[-2000:]
    stopped = [float(line.split()[1]) for line in out.splitlines() if line.startswith("stopped")]
    assert len(stopped) == 1, out
    assert stopped[0] - sent < DEADLINE, f"{stopped[0] - sent:.2f} s from SIGINT to the call's end"
    assert exited < EXIT_DEADLINE, f"{exited:.2f} s from SIGINT to exit"


IN_PROCESS_CHILD = PRELUDE + r"""
report = {}

def interrupted(call):
    # Whether call() raised KeyboardInterrupt, with the alarm disarmed after.
    try:
        call()
        return False
    except KeyboardInterrupt:
        return True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)

# A long batch stopped, then a short one on the same MipMap and pool.
mip = ffmip.MipMap(random_texture(1024, 1024, 4))
short = long_batch(300, 0.05, seed=2)
before = {m: ffmip.filter(mip, short, m, threads=2) for m in ("reference", "ewa", "ffm")}
alarm_raises(0.3)
report["long batch stopped"] = interrupted(lambda: ffmip.filter(mip, long_batch(4000, 1000.0), "reference", threads=2))
after = {m: ffmip.filter(mip, short, m, threads=2) for m in before}
report["same bits after"] = all(same_bits(before[m].colors, after[m].colors) and
                                same_bits(before[m].texels, after[m].texels) for m in before)

# Stopped while the texture is copied, the pyramid built, the row sums built.
tex = random_texture(4096, 4096, 4, seed=3)
alarm_raises(0.02)
report["copy stopped"] = interrupted(lambda: ffmip.MipMap(tex))
big, fresh = ffmip.MipMap(tex), ffmip.MipMap(tex)
probe = long_batch(2000, 0.01, seed=4)
alarm_raises(0.02)
report["pyramid stopped"] = interrupted(lambda: ffmip.filter(big, probe[:1], "trilinear", threads=1))
report["pyramid left unbuilt"] = not big.pyramid_built
alarm_raises(0.02)
report["row sums stopped"] = interrupted(lambda: ffmip.filter(big, probe[:1], "reference", threads=1))
report["same bits after builds"] = all(
    same_bits(ffmip.filter(big, probe, m, threads=2).colors, ffmip.filter(fresh, probe, m, threads=2).colors)
    for m in ("trilinear", "reference"))

# A non-main thread's filter: signals reach the main thread only, which stops
# waiting for it; the thread's call runs to its end and is right. (The main
# thread waits on an Event: Python 3.11's Thread.join, interrupted, marks a
# running thread stopped.)
medium = long_batch(300, 30.0, seed=5)
expected = ffmip.filter(mip, medium, "reference", threads=2)
results, done = [], threading.Event()

def work():
    results.append(ffmip.filter(mip, medium, "reference", threads=2))
    done.set()

worker = threading.Thread(target=work)
worker.start()
alarm_raises(0.05)
report["main thread stopped"] = interrupted(lambda: done.wait())
report["main thread stopped while the thread ran"] = not done.is_set()
worker.join()
report["thread's result right"] = len(results) == 1 and same_bits(results[0].colors, expected.colors)
print(json.dumps(report))
"""


def test_after_an_interrupt_the_next_call_gets_the_uninterrupted_bits():
    run = subprocess.run([sys.executable, "-c", f"UNIT = {UNIT!r}\n" + IN_PROCESS_CHILD], capture_output=True,
                         text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    report = json.loads(run.stdout.splitlines()[-1])
    assert report == {k: True for k in report} and len(report) == 10, report
