"""The worker pool behind threads > 1: batches from several Python threads at
once, and a child process after fork(), get the same bits as one thread; and
how long the workers poll (marked timing: they measure CPU time and wait on
the scheduler, so `./run bench` runs them, not the default run)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import ffmip

from helpers import mixed_quads, random_texture, same_bits


def _batch():
    mip = ffmip.MipMap(random_texture(64, 48, 4, seed=5))
    return mip, mixed_quads(12_000, 48, 64, seed=6)


def test_concurrent_callers_get_the_single_thread_result():
    """Batches overlap in time: one holds the pool, the others run on their own thread."""
    mip, q = _batch()
    expected = ffmip.filter(mip, q, "ffm", threads=1).colors
    results, errors = [], []

    def call():
        try:
            for _ in range(5):
                results.append(ffmip.filter(mip, q, "ffm", threads=2).colors)
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    callers = [threading.Thread(target=call) for _ in range(4)]
    for t in callers:
        t.start()
    for t in callers:
        t.join(timeout=120)
    assert not errors and len(results) == 20
    assert all(same_bits(expected, r) for r in results)


CHILD = r"""
import os, sys
sys.path.insert(0, sys.argv[1])
import numpy as np, ffmip
from helpers import mixed_quads, random_texture, same_bits
mip = ffmip.MipMap(random_texture(64, 48, 4, seed=5))
q = mixed_quads(12_000, 48, 64, seed=6)
expected = ffmip.filter(mip, q, "ffm", threads=1).colors
assert same_bits(expected, ffmip.filter(mip, q, "ffm", threads=2).colors)  # the pool now has a thread
pid = os.fork()
if pid == 0:  # the child: no pool threads came along; it must start its own, not wait for them
    ok = same_bits(expected, ffmip.filter(mip, q, "ffm", threads=2).colors)
    os._exit(0 if ok else 3)
_, status = os.waitpid(pid, 0)
sys.exit(os.waitstatus_to_exitcode(status))
"""


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork() on this platform")
def test_a_forked_child_filters_with_threads():
    helpers = os.path.dirname(__file__)
    run = subprocess.run([sys.executable, "-c", CHILD, helpers], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr


def test_worker_spin_is_checked_and_returns_the_previous_value():
    previous = ffmip.set_worker_spin(0.002)
    try:
        assert ffmip.worker_spin() == pytest.approx(0.002)
        assert ffmip.set_worker_spin(0) == pytest.approx(0.002)
        for bad, error in [("0.1", TypeError), (True, TypeError), (None, TypeError), (-0.001, ValueError),
                           (float("nan"), ValueError), (float("inf"), ValueError), (1.5, ValueError)]:
            with pytest.raises(error, match="seconds"):
                ffmip.set_worker_spin(bad)
        assert ffmip.worker_spin() == 0
    finally:
        ffmip.set_worker_spin(previous)


@pytest.mark.timing
@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs two cores")
def test_workers_poll_for_the_next_call_only_as_long_as_asked():
    """After a two-thread call the worker polls on its own core while the caller
    sleeps (process CPU time grows), or with spin 0 sleeps at once; the bits
    are the same either way."""
    mip, q = _batch()
    expected = ffmip.filter(mip, q, "ffm", threads=1).colors
    previous = ffmip.worker_spin()

    def cpu_while_idle(spin):
        ffmip.set_worker_spin(spin)
        colors = ffmip.filter(mip, q, "ffm", threads=2).colors  # the worker polls after this one
        c0 = time.process_time()
        time.sleep(0.3)
        return time.process_time() - c0, colors

    try:
        polling, colors_polling = cpu_while_idle(0.25)
        sleeping, colors_sleeping = cpu_while_idle(0.0)
    finally:
        ffmip.set_worker_spin(previous)
    assert same_bits(expected, colors_polling) and same_bits(expected, colors_sleeping)
    assert polling > 0.06, polling
    assert sleeping < 0.03, sleeping


@pytest.mark.timing
@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs two cores")
def test_a_small_batch_gets_a_second_thread_only_while_one_polls():
    """A polling worker starts without a kernel wake, so a batch needs fewer
    pixels to take it (filter.cpp's pixels_per_worker, a quarter of them)."""
    mip, q = _batch()
    trilinear = ffmip._native.Mode.trilinear
    previous = ffmip.worker_spin()
    try:
        ffmip.set_worker_spin(0.5)
        ffmip.filter(mip, q, "ffm", threads=2)  # the worker polls after this call
        deadline = time.perf_counter() + 0.4  # once it has been scheduled
        while True:
            polling = [ffmip._native.batch_workers(n, trilinear, 2) for n in (1024, 2048, 8192)]
            if polling[1] == 2 or time.perf_counter() > deadline:
                break
        ffmip.set_worker_spin(0.0)
        ffmip.filter(mip, q, "ffm", threads=2)  # and sleeps after this one
        time.sleep(0.05)
        sleeping = [ffmip._native.batch_workers(n, trilinear, 2) for n in (1024, 2048, 8192)]
    finally:
        ffmip.set_worker_spin(previous)
    assert polling == [1, 2, 2]
    assert sleeping == [1, 1, 2]
