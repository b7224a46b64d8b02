"""The GUI bake's job object, driven directly (no bpy, no modal loop)."""

import threading
from types import SimpleNamespace

import pytest

from ffmip.ui.job import BakeJob


class StepLog:
    """A stand-in for ffmip.blender.bake.Bake that records which step ran on
    which thread; ``gate`` (an Event) holds every filter step until set;
    ``fail`` = (step, frame) raises ValueError there."""

    def __init__(self, frames=(1, 2, 3), modes=("a", "b"), gate=None, fail=None):
        self.frames, self.modes = list(frames), list(modes)
        self.steps = len(self.frames) * (len(self.modes) + 1)
        self.gate, self.fail = gate, fail
        self.log = []
        self.finished = 0
        self.filtering = threading.Event()  # set when a filter step has begun

    def _record(self, *entry):
        self.log.append(entry + (threading.current_thread() is threading.main_thread(),))

    def prepare(self):
        if self.fail == ("prepare", None):
            raise ValueError("no image")
        self._record("prepare")

    def frame_footprints(self, frame):
        if self.fail == ("footprints", frame):
            raise ValueError(f"no camera at frame {frame}")
        self._record("footprints", frame)
        return SimpleNamespace(frame=frame)

    def filter_frame(self, view, mode):
        self.filtering.set()
        if self.gate is not None:
            assert self.gate.wait(10)
        if self.fail == ("filter", view.frame):
            raise ValueError(f"cannot filter frame {view.frame}")
        self._record("filter", view.frame, mode)

    def finish(self):
        self.finished += 1
        self._record("finish")
        return "result"


def test_job_runs_every_step_on_the_right_thread():
    bake = StepLog()
    job = BakeJob(bake)
    assert not job.running and job.progress == 0
    job.start()
    assert job.running
    job.wait()
    assert not job.poll() and not job.running and not job.cancelled
    assert job.result == "result" and bake.finished == 1 and job.progress == 1
    assert job.status == "ffmip bake 9/9: frame 3: b done"
    main = [e[:-1] for e in bake.log if e[-1]]
    worker = [e[:-1] for e in bake.log if not e[-1]]
    assert main == [("prepare",), ("footprints", 1), ("footprints", 2), ("footprints", 3), ("finish",)]
    assert worker == [("filter", f, m) for f in (1, 2, 3) for m in ("a", "b")]


def test_job_queues_at_most_lookahead_frames():
    gate = threading.Event()
    for lookahead in (1, 2):
        bake = StepLog(frames=range(1, 7), gate=gate)
        job = BakeJob(bake, lookahead=lookahead)
        job.start()
        for _ in range(20):
            assert job.poll()
        # One frame is with the worker (held at the gate), `lookahead` wait in the queue.
        footprints = [e for e in bake.log if e[0] == "footprints"]
        assert len(footprints) <= 1 + lookahead
        gate.set()
        job.wait()
        assert len([e for e in bake.log if e[0] == "filter"]) == 12
        gate.clear()


def test_cancel_stops_after_the_step_under_way():
    gate = threading.Event()
    bake = StepLog(gate=gate)
    job = BakeJob(bake)
    job.start()
    assert job.poll()  # frame 1's footprints go to the worker
    assert bake.filtering.wait(10)  # which now waits at the gate
    job.cancel()
    assert job.cancelled and "(cancelling)" in job.status
    gate.set()  # the filter step under way completes
    job.wait()
    filtered = [e[:-1] for e in bake.log if e[0] == "filter"]
    assert filtered == [("filter", 1, "a")]
    assert bake.finished == 1 and job.result == "result" and not job.running
    assert 0 < job.progress < 1


def test_cancel_before_any_frame():
    bake = StepLog()
    job = BakeJob(bake)
    job.start()
    job.cancel()
    job.wait()
    assert [e[0] for e in bake.log] == ["prepare", "finish"]


@pytest.mark.parametrize("fail", [("filter", 2), ("footprints", 2)])
def test_errors_reach_poll_after_the_finish(fail):
    bake = StepLog(fail=fail)
    job = BakeJob(bake)
    job.start()
    with pytest.raises(ValueError, match="frame 2"):
        job.wait()
    assert bake.finished == 1 and isinstance(job.error, ValueError)
    assert not job.poll()  # ended: the error is raised once
    assert not [e for e in bake.log if e[0] == "filter" and e[1] == 3]


def test_start_errors_and_misuse():
    bake = StepLog(fail=("prepare", None))
    job = BakeJob(bake)
    with pytest.raises(ValueError, match="no image"):
        job.start()
    with pytest.raises(RuntimeError, match="before start"):
        job.poll()
    ok = BakeJob(StepLog())
    ok.start()
    with pytest.raises(RuntimeError, match="already started"):
        ok.start()
    ok.wait()
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match="lookahead"):
            BakeJob(StepLog(), lookahead=bad)


def test_job_module_needs_no_bpy():
    import subprocess
    import sys

    code = "import sys; sys.modules['bpy'] = None\nimport ffmip.ui.job\nprint('ok')"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
