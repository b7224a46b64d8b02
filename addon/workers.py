"""The worker threads that :func:`ffmip.filter` runs on, and how long they
stay awake between calls.

The threads form one pool per process. After its part of a call a thread polls
for the next call for a while before it sleeps: a sleeping thread is woken
through the kernel, a cost that a small call would pay on every thread it
uses (``benchmarks/threads.py`` measures it), so calls that follow each other
closely start on threads already awake. OpenMP runtimes poll before they
sleep for the same reason.
"""

from __future__ import annotations

import math
import numbers

from . import _native
from .errors import OptionTypeError, OptionValueError

#: The longest poll set_worker_spin() takes, in seconds.
MAX_WORKER_SPIN = 1.0


def worker_spin() -> float:
    """Seconds a worker thread polls for the next call before it sleeps."""
    return _native.worker_spin_us() / 1e6


def set_worker_spin(seconds: float) -> float:
    """Sets how long (in seconds, 0 to 1; default 0.005) a worker thread polls
    for the next call after its part of one, and returns the previous value.
    Polling keeps a core busy: 0 sleeps at once, leaving the core to other
    work between calls. Takes effect from the next call."""
    if isinstance(seconds, bool) or not isinstance(seconds, numbers.Real):
        raise OptionTypeError(f"seconds must be a number, got {type(seconds).__name__}")
    if not (math.isfinite(seconds) and 0 <= seconds <= MAX_WORKER_SPIN):
        raise OptionValueError(f"seconds must be between 0 and {MAX_WORKER_SPIN:g}, got {seconds!r}")
    previous = worker_spin()
    _native.set_worker_spin_us(round(float(seconds) * 1e6))
    return previous
