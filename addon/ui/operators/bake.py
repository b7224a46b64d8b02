"""``ffmip.bake``: bakes the scene's ffmip settings.

``execute`` (background, scripts, Python's ``bpy.ops.ffmip.bake()``) runs
the whole bake and prints its progress; ``invoke`` (a click in the GUI)
runs it as a modal operator whose timer drives a :class:`ffmip.ui.job.BakeJob`:
footprints on the main thread, filtering and writing in a worker thread,
progress in the panel and the status bar, Esc to cancel.
"""

from __future__ import annotations

import bpy

from ...blender import bake
from ...errors import Error
from ..job import BakeJob

TIMER_SECONDS = 0.1

# The BakeJob a modal bake is running, if any (one at a time: see poll()).
_running: list = []

# Every ffmip.Error (the settings or the scene are wrong, the output folder
# unusable or holding files ffmip did not write) is reported in one line and
# cancels; warnings (the camera sees no target, frames of an earlier bake
# left in the folder) are reported as such. Any other exception is a bug and
# keeps its traceback.


def _summary(result) -> str:
    """What a bake wrote: files, modes, the frames every mode finished, the folder."""
    frames = result.finished_frames()
    shown = ", ".join(map(str, frames[:8])) + (", ..." if len(frames) > 8 else "")
    return (f"{len(result.files)} files for {len(result.modes)} modes, "
            f"{len(frames)} of {len(result.frames)} frames complete ({shown or 'none'}), in {result.out}")


def _reporter(operator):
    """A bake's ``warn``: each warning as the operator's WARNING report."""
    return lambda message: operator.report({"WARNING"}, f"ffmip: {message}")


class FFMIP_OT_bake(bpy.types.Operator):
    """Filter the image over the camera view with each chosen mode and write the results"""

    bl_idname = "ffmip.bake"
    bl_label = "Bake"
    # Changes no data in the .blend (it writes files and puts the frame back): no undo step.
    bl_options = {"REGISTER"}

    _job = None  # the running BakeJob (set by invoke)
    _timer = None

    @classmethod
    def poll(cls, context):
        progress = getattr(context.window_manager, "ffmip_progress", None)
        if progress is not None and progress.running:
            cls.poll_message_set("a bake is running")
            return False
        return context.scene is not None

    def execute(self, context):
        try:
            result = bake.bake_scene(context.scene, **context.scene.ffmip.bake_kwargs(context), progress=True,
                                     warn=_reporter(self))
        except Error as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"ffmip: wrote {_summary(result)}")
        return {"FINISHED"}

    def invoke(self, context, event):
        try:
            self._job = BakeJob(bake.Bake(context.scene, **context.scene.ffmip.bake_kwargs(context),
                                          warn=_reporter(self)))
            self._job.start()
        except Error as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        wm = context.window_manager
        wm.ffmip_progress.running, wm.ffmip_progress.factor = True, 0.0
        wm.ffmip_progress.text = self._job.status
        self._timer = wm.event_timer_add(TIMER_SECONDS, window=context.window)
        wm.modal_handler_add(self)
        _running.append(self._job)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        job = self._job
        if event.type == "ESC" and event.value == "PRESS":
            job.cancel()
            return {"RUNNING_MODAL"}
        if event.type != "TIMER":  # any timer's tick (Event does not say whose): polling is cheap when idle
            return {"PASS_THROUGH"}
        try:
            running = job.poll()
        except Error as e:
            self._end(context)
            self.report({"ERROR"}, f"{e} (wrote {_summary(job.result)})")
            return {"CANCELLED"}
        except BaseException:
            self._end(context)
            raise
        progress = context.window_manager.ffmip_progress
        progress.factor, progress.text = job.progress, job.status
        context.workspace.status_text_set(job.status + "   (Esc: cancel)")
        _redraw(context)
        if running:
            return {"RUNNING_MODAL"}
        self._end(context)
        if job.cancelled:
            self.report({"WARNING"}, f"ffmip: bake cancelled; wrote {_summary(job.result)}, whole files only")
            return {"CANCELLED"}
        self.report({"INFO"}, f"ffmip: wrote {_summary(job.result)}")
        return {"FINISHED"}

    def _end(self, context) -> None:
        _running.clear()
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.ffmip_progress.running = False
        context.workspace.status_text_set(None)
        _redraw(context)


def _redraw(context) -> None:
    """Redraws the editors that show the panel's progress bar."""
    for window in context.window_manager.windows:
        for area in window.screen.areas:
            if area.type in ("PROPERTIES", "NODE_EDITOR"):
                area.tag_redraw()


@bpy.app.handlers.persistent
def end_bake_on_load(*_args) -> None:
    """Opening another file ends modal operators without a word: cancel the
    running bake there (its finished files stay) and clear its progress, so
    the next file can bake."""
    for job in _running:
        job.cancel()
        try:
            job.wait()
        except Error:
            pass  # abandoned with its file; what it wrote is whole
    _running.clear()
    progress = getattr(bpy.context.window_manager, "ffmip_progress", None)
    if progress is not None:
        progress.running = False


classes = (FFMIP_OT_bake,)
# (handler list, function) pairs ffmip.ui.register() appends and unregister() removes.
handlers = ((bpy.app.handlers.load_pre, end_bake_on_load),)
