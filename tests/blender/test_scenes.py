"""The scene builders (ffmip.blender.scenes, blend_scenes/build.py)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import require, unavailable

bpy = require("bpy")

from ffmip import synthetic
from ffmip.blender import scene_footprints as fpm

ROOT = Path(__file__).resolve().parents[2]


def _area(quads):
    a, b = quads[..., 2, :] - quads[..., 0, :], quads[..., 3, :] - quads[..., 1, :]
    return 0.5 * np.abs(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])


@pytest.mark.parametrize("name", ["checkerboard", "map", "tunnel", "sphere", "camera_animation", "grazing_89", "seam",
                                  "tiny_texture"])
def test_every_scene_builds_and_has_footprints(scenes, name):
    scene = scenes.BUILDERS[name](size=48)
    image = bpy.data.images[scenes.IMAGES[name]]
    assert image.size[0] > 0 and image.packed_file is not None
    fp = fpm.footprints(scene, image=image)
    assert fp.mask.shape == (48, 48) and fp.mask.mean() > 0.3
    assert np.isfinite(fp.quads).all()


def test_checkerboard_is_the_synthetic_plane_view(scenes):
    scene = scenes.checkerboard(size=100, texture=64)
    fp = fpm.footprints(scene)
    quads, mask = synthetic.plane_view(100, 100, **scenes.CHECKER_VIEW)
    both = mask & fp.mask
    assert both.sum() > 0.9 * mask.sum()
    # The camera pose is stored in float32: relative error grows with distance.
    rel = np.abs(fp.quads[both] - quads[both]) / (1 + np.abs(quads[both]))
    assert rel.max() < 2e-5


def test_map_texture_is_the_photo_mosaic(scenes):
    tex = scenes.photo_mosaic()
    assert tex.shape == (2048, 2048, 4) and tex.dtype == np.float32
    assert tex[..., :3].min() >= 0 and tex[..., :3].max() <= 1 and (tex[..., 3] == 1).all()
    # Eight different photographs, each with real detail.
    tiles = [tex[r * 512 : (r + 1) * 512, c * 1024 : (c + 1) * 1024, :3] for r in range(4) for c in range(2)]
    for i in range(8):
        for j in range(i):
            assert np.abs(tiles[i] - tiles[j]).mean() > 0.02
    assert all(float(t.std()) > 0.02 for t in tiles)


def test_grazing_angle(scenes):
    scene = scenes.grazing(size=48, texture=64, angle_deg=89.0)
    bpy.context.view_layer.update()
    forward = -np.array(scene.camera.matrix_world, float)[:3, 2]
    assert math.degrees(math.acos(-forward[2])) == pytest.approx(89.0, abs=1e-4)
    fp = fpm.footprints(scene)
    q = fp.quads[fp.mask]
    edges = np.linalg.norm(q - np.roll(q, 1, axis=1), axis=-1)
    assert (edges.max(1) / np.maximum(edges.min(1), 1e-12)).max() > 50  # strongly anisotropic footprints


def test_seam_jumps_between_faces(scenes):
    scene = scenes.seam(size=64)
    fp = fpm.footprints(scene)
    tri = np.where(fp.mask, fp.triangle // 2, -1)  # face 0 (left) or 1 (right)
    left, right = tri[:, :-1] == 0, tri[:, 1:] == 1
    jumps = fp.uv[:, 1:, 0] - fp.uv[:, :-1, 0]
    assert (left & right).sum() > 10
    assert jumps[left & right].min() > 0.15  # the 0.5 -> 0.7 jump, beyond a pixel's own step


def test_tiny_texture_footprints_cover_the_whole_texture(scenes):
    scene = scenes.tiny_texture(size=48)
    fp = fpm.footprints(scene)
    assert np.median(_area(fp.quads[fp.mask])) > 4  # UV area: more than four whole copies of the texture


def test_sphere_shows_its_seam(scenes):
    scene = scenes.sphere(size=64, texture=64, segments=32, rings=16)
    fp = fpm.footprints(scene)
    u = fp.uv[fp.mask, 0]
    assert (u < 0.05).any() and (u > 0.95).any()


def test_camera_animation_moves(scenes):
    scene = scenes.camera_animation(size=32, texture=64, frames=12)
    assert (scene.frame_start, scene.frame_end) == (1, 12)
    a = fpm.footprints(scene)
    scene.frame_set(12)
    b = fpm.footprints(scene)
    both = a.mask & b.mask
    assert np.abs(a.uv[both] - b.uv[both]).max() > 0.5


def test_build_script_writes_blend_files_that_bake(tmp_path):
    out = tmp_path / "scenes"
    run = subprocess.run([sys.executable, str(ROOT / "blend_scenes" / "build.py"), "--out", str(out), "--only",
                          "seam,tiny_texture", "--size", "24"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in out.iterdir()) == ["seam.blend", "tiny_texture.blend"]
    bake = subprocess.run([sys.executable, "-m", "ffmip", "bake", str(out / "tiny_texture.blend"), "--image", "tiny",
                           "--modes", "ffm_adaptive", "--out", str(tmp_path / "baked"), "--quiet"],
                          capture_output=True, text=True, timeout=300)
    assert bake.returncode == 0, bake.stderr
    assert (tmp_path / "baked" / "ffm_adaptive" / "frame_0001.exr").is_file()


# Opens every scene file in Blender 4.2 LTS (a separate interpreter with the
# bpy 4.2 module: ./run test sets FFMIP_BPY42_PYTHON). Files from 5.x cannot
# open in 4.x (Blender reads forward-compatible files only within a series), so
# the check runs where the builders run on 4.5.
OPEN_IN_42 = r"""
import sys, bpy
for path, image in zip(sys.argv[1::2], sys.argv[2::2]):
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    assert scene.camera is not None, (path, "no camera")
    img = bpy.data.images[image]
    assert img.packed_file is not None and img.size[0] > 0, (path, image)
    assert any(ob.type == "MESH" and ob.data.uv_layers for ob in scene.objects), (path, "no UV-mapped mesh")
    print("opened", path)
"""


def test_scenes_built_with_45_open_in_42(tmp_path, scenes):
    import os

    if bpy.app.version[:2] != (4, 5):
        pytest.skip(f"the 4.2 check runs on files built by bpy 4.5 (this is {bpy.app.version_string})")
    py42 = os.environ.get("FFMIP_BPY42_PYTHON")
    if not py42:
        unavailable("set FFMIP_BPY42_PYTHON to a Python with the bpy 4.2 module (./run test does)")
    out = tmp_path / "scenes"
    build = subprocess.run([sys.executable, str(ROOT / "blend_scenes" / "build.py"), "--out", str(out), "--size", "24"],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr
    names = sorted(scenes.BUILDERS)
    args = [a for n in names for a in (str(out / f"{n}.blend"), scenes.IMAGES[n])]
    opened = subprocess.run([py42, "-c", OPEN_IN_42, *args], capture_output=True, text=True, timeout=600)
    assert opened.returncode == 0, opened.stdout[-2000:] + opened.stderr[-2000:]
    assert opened.stdout.count("opened ") == len(names)
