"""The Bake and Open Output Folder operators through bpy.ops, the settings
they read, and the GUI job on a real bake."""

import dataclasses
import time
from pathlib import Path
from types import SimpleNamespace

import json

import pytest
from conftest import require

bpy = require("bpy")

import ffmip
from ffmip.blender import bake
from ffmip.ui import properties
from ffmip.ui.job import BakeJob
from ffmip.ui.operators import open_output_folder
from ffmip.ui.operators.bake import FFMIP_OT_bake


def _tree(root):
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(Path(root).rglob("*")) if p.is_file()}


def _images(tree):
    return {k: v for k, v in tree.items() if not k.endswith(".json")}


def test_settings_give_the_bake_kwargs(board, tmp_path, blank):
    s, ctx = board.ffmip, bpy.context
    kw = s.bake_kwargs(ctx)
    defaults = {k: v for k, v in ffmip.FilterOptions().to_dict().items() if k not in properties.NOT_SCENE_OPTIONS}
    assert kw == dict(out=str(tmp_path / "out"), image=bpy.data.images["checkerboard"], modes=["trilinear", "ffm"],
                      frames=None, camera=None, objects=None, uv_map=None, wrap=None, threads=0, **defaults)
    other = blank.add_camera("Other", location=(0, 0, 1))
    group = bpy.data.collections.new("targets")
    board.collection.children.link(group)
    group.objects.link(bpy.data.objects["ground"])
    group.objects.link(other)  # not a mesh: left out
    s.camera, s.targets, s.collection, s.uv_map, s.wrap = other, "COLLECTION", group, "UVMap", "clamp"
    s.use_frame_range, s.frame_start, s.frame_end = True, 2, 4
    s.M, s.snapping = "32", "integer"
    s.use_default_modes = True
    kw = s.bake_kwargs(ctx)
    assert (kw["camera"], kw["objects"], kw["uv_map"], kw["wrap"]) == (other, ["ground"], "UVMap", "clamp")
    assert kw["frames"] == range(2, 5) and kw["modes"] == ["trilinear", "ffm", "ffm_adaptive", "reference"]
    assert (kw["M"], kw["snapping"]) == (32, "integer")
    # Every filter option reaches the kwargs in its own type.
    fields = [f for f in dataclasses.fields(properties.FilterOptions) if f.name not in properties.NOT_SCENE_OPTIONS]
    assert [f.name for f in fields] == list(properties.OPTION_NAMES)
    for f in fields:
        assert type(kw[f.name]) is type(f.default)


def test_incomplete_settings_are_refused(board):
    s, ctx = board.ffmip, bpy.context
    cases = [
        (dict(image=None), "choose the image"),
        (dict(use_frame_range=True, frame_start=5, frame_end=3), r"ends \(3\) before it starts \(5\)"),
        (dict(targets="COLLECTION"), "choose the collection"),
        (dict(use_default_modes=False, modes=set()), "at least one mode"),
        (dict(output_dir="//ffmip/"), "save the file first"),
    ]
    for change, message in cases:
        before = {k: getattr(s, k) for k in change}
        for k, v in change.items():
            setattr(s, k, v)
        with pytest.raises(ffmip.BakeError, match=message):
            s.bake_kwargs(ctx)
        for k, v in before.items():
            setattr(s, k, v)


def test_bake_operator_writes_what_bake_scene_writes(board, tmp_path, capsys):
    assert bpy.ops.ffmip.bake() == {"FINISHED"}
    got = _tree(tmp_path / "out")
    assert sorted(got) == sorted(f"{m}/{n}" for m in ("trilinear", "ffm")
                                 for n in ("frame_0001.exr", "frame_0001.png", "stats.json"))
    want = bake.bake_scene(board, **dict(board.ffmip.bake_kwargs(bpy.context), out=tmp_path / "direct"), progress=False)
    assert _images(got) == _images(_tree(tmp_path / "direct")) and len(want.files) == 6
    printed = capsys.readouterr()
    assert "frame 1: ffm" in printed.err and "3/3" in printed.err and "ffmip: wrote 6 files for 2 modes, 1 of 1 frames complete (1), in" in printed.out


def test_panel_options_reach_the_bake(board, tmp_path):
    """Every filter option the panel sets is what the bake runs with and records."""
    s = board.ffmip
    s.M, s.snapping, s.isotropy_limit, s.midline_width, s.two_windows = "32", "integer", 3.5, 1.0, False
    assert bpy.ops.ffmip.bake() == {"FINISHED"}
    recorded = json.loads((tmp_path / "out" / "ffm" / "stats.json").read_text())["options"]
    want = ffmip.FilterOptions(mode="ffm", M=32, snapping="integer", isotropy_limit=3.5, midline_width=1.0,
                               two_windows=False)
    assert recorded == want.to_dict()


def test_bake_operator_reports_bad_input(board):
    board.ffmip.image = None
    with pytest.raises(RuntimeError, match="choose the image to bake in the ffmip panel"):
        bpy.ops.ffmip.bake()
    board.ffmip.image = bpy.data.images["checkerboard"]
    board.camera = None
    with pytest.raises(RuntimeError, match="has no active camera") as e:
        bpy.ops.ffmip.bake()
    assert "Traceback" not in str(e.value)


def test_undo_after_the_bake(board, tmp_path):
    """The bake adds no undo step of its own; undoing around it restores the
    settings and the frame, and the settings still bake."""
    board.frame_current = 3
    bpy.ops.ed.undo_push(message="before")
    assert bpy.ops.ffmip.bake() == {"FINISHED"}
    assert board.frame_current == 3
    bpy.context.scene.ffmip.M = "32"
    bpy.ops.ed.undo_push(message="M 32")
    bpy.ops.ed.undo()
    scene = bpy.context.scene  # undo reloads the data: look it up again
    s = scene.ffmip
    assert s.M == "16" and s.image.name == "checkerboard" and scene.frame_current == 3
    s.output_dir = str(tmp_path / "after_undo")
    assert bpy.ops.ffmip.bake() == {"FINISHED"}
    assert _images(_tree(tmp_path / "after_undo")) == _images(_tree(tmp_path / "out"))


def test_job_on_a_real_bake_and_its_cancel(board, tmp_path):
    kwargs = board.ffmip.bake_kwargs(bpy.context)
    kwargs.update(frames=range(1, 4), timing=False)
    cam = board.camera
    cam.keyframe_insert("location", frame=1)
    cam.location.x += 0.2
    cam.keyframe_insert("location", frame=3)
    board.frame_set(2)
    job = BakeJob(bake.Bake(board, **dict(kwargs, out=tmp_path / "job")))
    job.start()
    job.wait()
    assert board.frame_current == 2
    direct = bake.bake_scene(board, **dict(kwargs, out=tmp_path / "direct"), progress=False)
    assert _tree(tmp_path / "job") == _tree(tmp_path / "direct") and job.result.files == [
        tmp_path / "job" / f.relative_to(tmp_path / "direct") for f in direct.files]

    job = BakeJob(bake.Bake(board, **dict(kwargs, out=tmp_path / "cancelled")))
    job.start()
    assert job.poll()  # frame 1's footprints are queued
    job.cancel()
    job.wait()
    assert job.cancelled and board.frame_current == 2
    written = _tree(tmp_path / "cancelled")
    assert sorted(written) == sorted(str(f.relative_to(tmp_path / "cancelled")) for f in job.result.files)
    assert len(written) < len(direct.files)
    for name, data in written.items():  # whole files only, each as the full bake wrote it
        if not name.endswith(".json"):
            assert data == _tree(tmp_path / "direct")[name]
    assert not [p for p in (tmp_path / "cancelled").rglob(".*")]


class WindowManager:
    """The parts of bpy.types.WindowManager the modal bake uses (background
    mode has no window, timers or modal handlers)."""

    def __init__(self):
        self.ffmip_progress = SimpleNamespace(running=False, factor=0.0, text="")
        self.timers, self.handlers, self.windows = [], [], []

    def event_timer_add(self, step, window=None):
        self.timers.append(object())
        return self.timers[-1]

    def event_timer_remove(self, timer):
        self.timers.remove(timer)

    def modal_handler_add(self, op):
        self.handlers.append(op)


def _modal_bake(events):
    """Runs FFMIP_OT_bake's invoke, then modal on each of ``events`` until it
    ends; returns (operator stand-in, context, results)."""
    wm, status = WindowManager(), []
    ctx = SimpleNamespace(scene=bpy.context.scene, preferences=bpy.context.preferences, window_manager=wm,
                          window=None, workspace=SimpleNamespace(status_text_set=status.append))
    op = SimpleNamespace(reports=[])
    op.report = lambda kind, message: op.reports.append((kind, message))
    op._end = lambda context: FFMIP_OT_bake._end(op, context)
    results = [FFMIP_OT_bake.invoke(op, ctx, None)]
    if results[0] == {"RUNNING_MODAL"}:
        assert wm.handlers == [op] and wm.ffmip_progress.running
        assert len(wm.timers) == 1
        for event in events:
            results.append(FFMIP_OT_bake.modal(op, ctx, event))
            if results[-1] != {"RUNNING_MODAL"} and results[-1] != {"PASS_THROUGH"}:
                break
            time.sleep(0.005)
    ctx.status = status
    return op, ctx, results


def _ticks(first=()):
    yield from first
    for _ in range(10000):
        yield SimpleNamespace(type="TIMER", value="NOTHING")


def test_modal_bake_runs_the_job_from_its_timer(board, tmp_path):
    mouse = SimpleNamespace(type="MOUSEMOVE", value="NOTHING")
    op, ctx, results = _modal_bake(_ticks([mouse]))
    assert results[1] == {"PASS_THROUGH"} and results[-1] == {"FINISHED"}
    assert op.reports == [({"INFO"}, f"ffmip: wrote 6 files for 2 modes, 1 of 1 frames complete (1), in {tmp_path / 'out'}")]
    wm = ctx.window_manager
    assert not wm.timers and not wm.ffmip_progress.running and wm.ffmip_progress.factor == 1
    assert ctx.status[-1] is None and ctx.status[-2].startswith("ffmip bake 3/3: frame 1: ffm done")
    assert len(_tree(tmp_path / "out")) == 6


def test_modal_bake_esc_cancels(board, tmp_path):
    board.ffmip.use_frame_range, board.ffmip.frame_start, board.ffmip.frame_end = True, 1, 20
    esc = SimpleNamespace(type="ESC", value="PRESS")
    op, ctx, results = _modal_bake(_ticks([esc]))
    assert results[-1] == {"CANCELLED"} and op.reports[0][0] == {"WARNING"}
    assert "bake cancelled; wrote" in op.reports[0][1] and "whole files only" in op.reports[0][1]
    assert " of 20 frames complete (" in op.reports[0][1]
    assert len(_tree(tmp_path / "out")) < 20 * 4 + 2 and not ctx.window_manager.timers


def test_modal_bake_reports_bad_input(board):
    board.ffmip.image = None
    op, ctx, results = _modal_bake(())
    assert results == [{"CANCELLED"}] and op.reports == [({"ERROR"}, "choose the image to bake in the ffmip panel")]
    assert not ctx.window_manager.ffmip_progress.running
    board.ffmip.image = bpy.data.images["checkerboard"]
    board.ffmip.uv_map = "missing"  # footprints fail on the main thread, in poll()
    op, ctx, results = _modal_bake(_ticks())
    assert results[-1] == {"CANCELLED"} and op.reports[0][0] == {"ERROR"}
    assert "has no UV map 'missing'" in op.reports[0][1] and "(wrote 0 files for 2 modes, 0 of 1 frames complete (none)" in op.reports[0][1]
    assert not ctx.window_manager.ffmip_progress.running and not ctx.window_manager.timers


def test_opening_a_file_ends_a_modal_bake(board, tmp_path):
    """A file load drops modal operators: the load_pre handler cancels the
    bake, lets its worker finish the step under way, and clears the progress."""
    from ffmip.ui.operators import bake as bake_operator

    saved = tmp_path / "other.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(saved), copy=True)
    board.ffmip.use_frame_range, board.ffmip.frame_start, board.ffmip.frame_end = True, 1, 20
    op, ctx, results = _modal_bake([SimpleNamespace(type="TIMER", value="NOTHING")])
    assert results[-1] == {"RUNNING_MODAL"}
    job = bake_operator._running[0]
    bpy.context.window_manager.ffmip_progress.running = True  # as invoke sets it on the real window manager
    bpy.ops.wm.open_mainfile(filepath=str(saved))
    assert not bake_operator._running and not job.running and job.cancelled and job.result is not None
    assert not bpy.context.window_manager.ffmip_progress.running
    assert len(job.result.files) < 20 * 4 + 2


def test_open_output_folder(board, tmp_path, monkeypatch):
    opened = []
    monkeypatch.setattr(open_output_folder, "open_folder", opened.append)
    with pytest.raises(RuntimeError, match="does not exist yet: bake first"):
        bpy.ops.ffmip.open_output_folder()
    assert bpy.ops.ffmip.bake() == {"FINISHED"}
    assert bpy.ops.ffmip.open_output_folder() == {"FINISHED"}
    assert opened == [str(tmp_path / "out")]
    board.ffmip.output_dir = "//ffmip/"
    with pytest.raises(RuntimeError, match="save the file first"):
        bpy.ops.ffmip.open_output_folder()


def test_option_properties_follow_the_fields():
    """The generator against the FilterOptions contract: choices become an
    enum (ints by their names), bools, ints and floats keep their ranges."""

    @dataclasses.dataclass(frozen=True)
    class Options:
        mode: str = dataclasses.field(default="ffm", metadata={"choices": ("ffm", "ewa")})
        M: int = dataclasses.field(default=16, metadata={"doc": "texels", "choices": (8, 16)})
        weights: str = dataclasses.field(default="byte", metadata={"doc": "w", "choices": ("byte", "float")})
        limit: float = dataclasses.field(default=2.0, metadata={"doc": "l", "minimum": 1.0, "maximum": None})
        probes: int = dataclasses.field(default=16, metadata={"doc": "p", "minimum": 1, "maximum": 1024})
        two_windows: bool = dataclasses.field(default=True, metadata={"doc": "t"})
        threads: int = 0

    props = properties.option_properties(Options)
    assert list(props) == ["M", "weights", "limit", "probes", "two_windows"]
    group = type("FFMIP_TestOptions", (bpy.types.PropertyGroup,), {"__annotations__": props})
    bpy.utils.register_class(group)
    try:
        bpy.types.Scene.ffmip_test_options = bpy.props.PointerProperty(type=group)
        try:
            s = bpy.context.scene.ffmip_test_options
            rna = s.bl_rna.properties
            assert [i.identifier for i in rna["M"].enum_items] == ["8", "16"] and s.M == "16"
            assert rna["M"].description == "texels"
            assert (rna["limit"].hard_min, rna["probes"].hard_min, rna["probes"].hard_max) == (1.0, 1, 1024)
            assert properties.option_values(s, Options) == dict(M=16, weights="byte", limit=2.0, probes=16,
                                                                two_windows=True)
            s.M, s.limit, s.two_windows = "8", 0.5, False
            assert s.limit == 1.0  # the minimum holds
            assert properties.option_values(s, Options)["M"] == 8
        finally:
            del bpy.types.Scene.ffmip_test_options
    finally:
        bpy.utils.unregister_class(group)

    @dataclasses.dataclass
    class Odd:
        name: tuple = ()

    with pytest.raises(TypeError, match="Odd|name"):
        properties.option_properties(Odd)
