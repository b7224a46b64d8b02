"""The Bake operator's background work as a plain-Python object, so the GUI's
modal operator stays a thin timer loop and the work is tested without one.

:class:`BakeJob` drives a :class:`ffmip.blender.bake.Bake` (or anything with
its ``frames``, ``modes``, ``steps``, ``prepare()``, ``frame_footprints(frame)``,
``filter_frame(view, mode)`` and ``finish()``): each :meth:`BakeJob.poll` on
the main thread computes the next frame's footprints (bpy data is touched only
there) and queues them for one worker thread, which filters and writes each
mode (the native core releases the GIL, so the interface stays responsive).
:meth:`BakeJob.cancel` stops after the step under way; every file is written
atomically, so a cancelled bake leaves whole files only.

This module imports no bpy.
"""

from __future__ import annotations

import queue
import threading

_DONE = object()  # the queue's end mark


class BakeJob:
    """A bake run step by step: :meth:`start`, then :meth:`poll` until it
    returns False, with :meth:`cancel` at any time.

    ``lookahead``: frames whose footprints may wait for the worker (>= 1);
    more overlap the main thread's work with the worker's at the cost of
    holding more footprints in memory.
    """

    def __init__(self, bake, *, lookahead: int = 1):
        if isinstance(lookahead, bool) or not isinstance(lookahead, int) or lookahead < 1:
            raise ValueError(f"lookahead must be an int >= 1, got {lookahead!r}")
        self.bake = bake
        self.result = None
        self.error: BaseException | None = None
        self._queue: queue.Queue = queue.Queue(maxsize=lookahead)
        self._cancel = threading.Event()
        self._lock = threading.Lock()
        self._done_steps = 0
        self._label = "starting"
        self._next_frame = 0  # index into bake.frames of the next frame to queue
        self._closed = False  # the end mark is in the queue
        self._thread: threading.Thread | None = None

    # ---- State the interface reads --------------------------------------------------

    @property
    def progress(self) -> float:
        """Fraction of the steps done, 0 to 1."""
        with self._lock:
            return self._done_steps / max(self.bake.steps, 1)

    @property
    def status(self) -> str:
        """What the job is doing, one line for the status bar."""
        with self._lock:
            done, label = self._done_steps, self._label
        state = " (cancelling)" if self.cancelled and self.running else ""
        return f"ffmip bake {done}/{self.bake.steps}: {label}{state}"

    @property
    def running(self) -> bool:
        return self._thread is not None and self.result is None

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    # ---- Driving ---------------------------------------------------------------------

    def start(self) -> None:
        """Prepares the bake (main thread) and starts the worker. Errors of
        ``prepare()`` (no such image, ...) propagate and nothing runs."""
        if self._thread is not None:
            raise RuntimeError("this BakeJob has already started")
        self.bake.prepare()
        self._thread = threading.Thread(target=self._work, name="ffmip-bake", daemon=True)
        self._thread.start()

    def poll(self) -> bool:
        """One main-thread step: queues the next frame's footprints when the
        worker has room. Returns True while the job runs; when it ends
        (done, cancelled or failed) it calls the bake's ``finish()``, sets
        :attr:`result` and returns False. A failure, in the worker or here,
        is raised after the finish (and kept in :attr:`error`)."""
        if self._thread is None:
            raise RuntimeError("BakeJob.poll() before start()")
        if self.result is not None:
            return False
        try:
            if self.error is None and not self.cancelled:
                self._queue_next_frame()
        except BaseException as e:  # noqa: BLE001 - re-raised below, once the worker has stopped
            self.error = e
            self._cancel.set()
        if self.error is not None or self.cancelled:
            self._close()
        if self._thread.is_alive():
            return True
        self._thread.join()
        self.result = self.bake.finish()
        if self.error is not None:
            raise self.error
        return False

    def cancel(self) -> None:
        """Asks the job to stop after the step under way; :meth:`poll` then
        returns False once the worker has stopped."""
        self._cancel.set()
        self._close()

    def wait(self) -> None:
        """Polls until the job ends (scripts and tests; the modal operator
        polls from its timer instead)."""
        while self.poll():
            self._thread.join(timeout=0.01)

    # ---- Internals -------------------------------------------------------------------

    def _queue_next_frame(self) -> None:
        frames = self.bake.frames
        if self._next_frame < len(frames):
            if self._queue.full():
                return
            frame = frames[self._next_frame]
            self._set_label(f"frame {frame}: footprints")
            view = self.bake.frame_footprints(frame)
            self._queue.put_nowait(view)  # only this thread puts, and there was room
            self._next_frame += 1
            self._step(f"frame {frame}: footprints")
        if self._next_frame == len(frames):
            self._close()

    def _close(self) -> None:
        """Puts the end mark in the queue once there is room for it."""
        if not self._closed:
            try:
                self._queue.put_nowait(_DONE)
                self._closed = True
            except queue.Full:  # the worker takes a frame, sees the cancel and stops
                pass

    def _work(self) -> None:
        try:
            while not self._cancel.is_set():
                view = self._queue.get()
                if view is _DONE:
                    return
                for mode in self.bake.modes:
                    if self._cancel.is_set():
                        return
                    self._set_label(f"frame {view.frame}: {mode}")
                    self.bake.filter_frame(view, mode)
                    self._step(f"frame {view.frame}: {mode}")
        except BaseException as e:  # noqa: BLE001 - handed to the main thread by poll()
            self.error = e
            self._cancel.set()

    def _set_label(self, label: str) -> None:
        with self._lock:
            self._label = label

    def _step(self, label: str) -> None:
        with self._lock:
            self._done_steps += 1
            self._label = f"{label} done"
