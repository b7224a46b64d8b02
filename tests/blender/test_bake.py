"""The Blender bake, the images it reads, and its command lines."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import require, unavailable

bpy = require("bpy")

import ffmip
from ffmip import bake as writer
from ffmip import io
from ffmip.blender import bake, cli, images
from ffmip.blender import scene_footprints as fpm


def _tree(root):
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _small_checkerboard(scenes):
    return scenes.checkerboard(size=48, texture=64, squares=8)


def _read_exr(path):
    oiio = require("OpenImageIO")
    inp = oiio.ImageInput.open(str(path))
    img = inp.read_image("float")[::-1]
    inp.close()
    return img


def test_bake_writes_every_file_and_rerun_gives_same_bytes(scenes, tmp_path):
    scene = _small_checkerboard(scenes)
    modes = ["trilinear", "ffm", "ffm_adaptive"]
    a = bake.bake_scene(scene, out=tmp_path / "a", image="checkerboard", modes=modes, timing=False, progress=False)
    b = bake.bake_scene(scene, out=tmp_path / "b", image="checkerboard", modes=modes, timing=False, progress=False)
    ta, tb = _tree(tmp_path / "a"), _tree(tmp_path / "b")
    assert sorted(ta) == sorted(f"{m}/{n}" for m in modes for n in ("frame_0001.exr", "frame_0001.png", "stats.json"))
    assert ta == tb
    assert len(a.files) == 9
    # No temporary files left behind.
    assert not [p for p in (tmp_path / "a").rglob(".*")]
    # With timings only stats.json may differ.
    c = bake.bake_scene(scene, out=tmp_path / "c", image="checkerboard", modes=modes, progress=False)
    tc = _tree(tmp_path / "c")
    assert {k: v for k, v in tc.items() if not k.endswith(".json")} == {k: v for k, v in ta.items() if not k.endswith(".json")}
    st = json.loads(tc["ffm_adaptive/stats.json"])
    assert st["frames"][0]["timing"]["filter_s"] >= 0 and st["texture"]["image"] == "checkerboard"
    assert st["frames"][0]["path_distribution"]["pixels_filtered"] == int(a.mask.sum())


def test_bake_images_are_the_filtered_footprints(scenes, tmp_path):
    scene = _small_checkerboard(scenes)
    res = bake.bake_scene(scene, out=tmp_path, image="checkerboard", modes=["ffm"], progress=False)
    fp = fpm.footprints(scene)
    mip = ffmip.MipMap(images.image_texels(bpy.data.images["checkerboard"])[..., :3])
    want = ffmip.filter(mip, fp.quads[fp.mask], "ffm").colors
    got = _read_exr(tmp_path / "ffm" / "frame_0001.exr")
    assert np.array_equal(got[fp.mask, :3], want)
    assert np.array_equal(got[..., 3], fp.mask.astype(np.float32))
    assert not got[~fp.mask].any()
    assert np.array_equal(res.last["ffm"], got)


def test_a_frame_gathers_its_footprints_once_for_every_mode(scenes, tmp_path, monkeypatch):
    """Each mode of a frame filters the same gathered quads (FrameView.selected),
    and gets what ffmip.filter gives on them."""
    scene = _small_checkerboard(scenes)
    job = bake.Bake(scene, out=tmp_path, image="checkerboard", modes="trilinear,ffm,reference")
    job.prepare()
    view = job.frame_footprints(1)
    given = []
    filter_selected = writer.filter_selected
    monkeypatch.setattr(writer, "filter_selected", lambda mip, selected, *a, **k: given.append(selected) or
                        filter_selected(mip, selected, *a, **k))
    for mode in job.modes:
        job.filter_frame(view, mode)
    job.finish()
    fp = view.footprints
    assert len(given) == 3 and all(q is given[0] for q in given)
    assert np.array_equal(given[0], fp.quads[fp.mask])
    for mode in job.modes:
        want = ffmip.filter(job.mip, fp.quads[fp.mask], mode).colors
        assert np.array_equal(job.result.last[mode][fp.mask, :3], want), mode


def test_bake_animation_frame_range(scenes, tmp_path):
    scene = _small_checkerboard(scenes)
    cam = scene.camera
    cam.keyframe_insert("location", frame=1)
    cam.location.x += 0.3
    cam.keyframe_insert("location", frame=3)
    scene.frame_set(2)
    res = bake.bake_scene(scene, out=tmp_path, image="checkerboard", modes="trilinear", frames="1-3", progress=False)
    assert res.frames == [1, 2, 3] and scene.frame_current == 2
    names = sorted(p.name for p in (tmp_path / "trilinear").iterdir())
    assert names == ["frame_0001.exr", "frame_0001.png", "frame_0002.exr", "frame_0002.png", "frame_0003.exr",
                     "frame_0003.png", "stats.json"]
    st = json.loads((tmp_path / "trilinear" / "stats.json").read_text())
    assert [f["frame"] for f in st["frames"]] == [1, 2, 3]
    f1, f3 = (_read_exr(tmp_path / "trilinear" / f"frame_000{k}.exr") for k in (1, 3))
    assert not np.array_equal(f1, f3)


def test_parse_frames(scenes):
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end, scene.frame_current = 3, 7, 5
    assert bake.parse_frames(None, scene) == [5]
    assert bake.parse_frames("4", scene) == [4]
    assert bake.parse_frames("2-6:2", scene) == [2, 4, 6]
    assert bake.parse_frames("scene", scene) == [3, 4, 5, 6, 7]
    assert bake.parse_frames("-2-1", scene) == [-2, -1, 0, 1]
    for bad in ("x", "5-3", "1-3:0"):
        with pytest.raises(writer.BakeError):
            bake.parse_frames(bad, scene)


# ---- Images -----------------------------------------------------------------------------


def test_bake_from_image_file(scenes, tmp_path):
    oiio = require("OpenImageIO")
    scene = _small_checkerboard(scenes)
    tex = np.random.default_rng(2).uniform(0, 1, (32, 32, 4)).astype(np.float32)
    tex[..., 3] = 1
    path = tmp_path / "t.exr"
    io.write_exr(path, tex)
    res = bake.bake_scene(scene, out=tmp_path / "o", image_file=path, modes=["bilinear"], objects=["ground"],
                          progress=False)
    fp = fpm.footprints(scene)
    want = ffmip.filter(ffmip.MipMap(tex[..., :3]), fp.quads[fp.mask], "bilinear").colors
    assert np.array_equal(res.last["bilinear"][fp.mask, :3], want)
    # The scene's image picks the objects, the file gives the texels.
    both = bake.bake_scene(scene, out=tmp_path / "p", image="checkerboard", image_file=path, modes=["bilinear"],
                           progress=False)
    assert np.array_equal(both.last["bilinear"], res.last["bilinear"])
    st = json.loads((tmp_path / "p" / "bilinear" / "stats.json").read_text())
    assert st["texture"]["file"] == "t.exr" and st["objects"] == ["ground"]


# ---- Command lines ----------------------------------------------------------------------


def _save_scene(scenes, tmp_path):
    _small_checkerboard(scenes)
    path = tmp_path / "board.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def test_python_m_ffmip_bake(scenes, tmp_path):
    blend = _save_scene(scenes, tmp_path)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "ffmip", "bake", str(blend), "--image", "checkerboard", "--modes", "trilinear,ffm",
           "--out", str(out), "--no-timing", "--quiet"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "wrote 6 files for 2 modes x 1 frames" in run.stdout
    # The same options through the Blender command-line entry give the same bytes.
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    assert cli.main(["bake", "--image", "checkerboard", "--modes", "trilinear,ffm", "--out", str(tmp_path / "again"),
                     "--no-timing", "--quiet"]) == 0
    assert _tree(out) == _tree(tmp_path / "again")


def test_cli_reports_bad_input(scenes, tmp_path, capsys):
    blend = _save_scene(scenes, tmp_path)
    assert cli.main(["bake", str(blend), "--image", "nope", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    assert "no image named 'nope'" in capsys.readouterr().err
    assert cli.main(["bake", str(tmp_path / "missing.blend"), "--image", "x", "--quiet"]) == 2
    assert "no such .blend file" in capsys.readouterr().err
    assert cli.main(["bake", str(blend), "--image", "checkerboard", "--modes", "ffm,fast", "--quiet"]) == 2
    assert "unknown mode(s) fast" in capsys.readouterr().err
    assert cli.main(["bake", "--modes", "ffm"]) == 2
    assert "give the texture: --image NAME" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_register_cli_command(scenes):
    if not hasattr(bpy.utils, "register_cli_command"):
        unavailable("bpy.utils.register_cli_command needs Blender 4.2+")
    cli.register()
    try:
        assert cli._handle is not None
        cli.register()  # idempotent
    finally:
        cli.unregister()
    assert cli._handle is None


def test_demo_command(scenes, tmp_path, capsys):
    from ffmip.__main__ import main

    assert main(["demo", "--out", str(tmp_path), "--size", "40", "--checker-size", "64", "--quiet"]) == 0
    text = (tmp_path / "summary.txt").read_text()
    for mode in ffmip.MODES:
        assert mode in text
        assert (tmp_path / mode / "frame_0001.exr").is_file()
    ref_line = next(l for l in text.splitlines() if l.startswith("reference "))
    assert ref_line.split()[-1] == "0.00000"
    assert "ffm_adaptive paths over" in text
    # The "other" share is broken down by path name, and the parts add up to it.
    line = next(l for l in text.splitlines() if l.startswith("ffm_adaptive paths over"))
    m = re.search(r"other ([\d.]+)%(?: \((.*)\))?$", line)
    parts = [float(p.rsplit(" ", 1)[1].rstrip("%")) for p in m.group(2).split(", ")] if m.group(2) else []
    assert abs(sum(parts) - float(m.group(1))) < 0.05 * max(len(parts), 1)
    assert text in capsys.readouterr().out


def test_blender_reads_the_written_files(scenes, tmp_path):
    """Blender's own image readers load the bake's EXR (float, exact) and PNG."""
    scene = _small_checkerboard(scenes)
    res = bake.bake_scene(scene, out=tmp_path, image="checkerboard", modes=["trilinear"], progress=False)
    exr = bpy.data.images.load(str(tmp_path / "trilinear" / "frame_0001.exr"))
    assert exr.is_float and tuple(exr.size) == (48, 48)
    px = np.empty(48 * 48 * 4, np.float32)
    exr.pixels.foreach_get(px)
    # Blender keeps EXR colour scene-linear and may premultiply: compare where alpha is 1 or 0.
    px = px.reshape(48, 48, 4)
    want = res.last["trilinear"]
    assert np.array_equal(px[..., 3], want[..., 3])
    on = want[..., 3] == 1
    assert np.abs(px[on] - want[on]).max() < 1e-6
    png = bpy.data.images.load(str(tmp_path / "trilinear" / "frame_0001.png"))
    assert not png.is_float and tuple(png.size) == (48, 48)
    b = np.empty(48 * 48 * 4, np.float32)
    png.pixels.foreach_get(b)
    b = b.reshape(48, 48, 4)
    assert np.array_equal(np.round(b[..., 3] * 255), np.round(want[..., 3] * 255))
    srgb = np.clip(io.builtin_config().from_scene_linear(want[..., :3], "sRGB"), 0, 1)
    assert np.abs(b[on, :3] - srgb[on]).max() < 1 / 255 + 1e-6
