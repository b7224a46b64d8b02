"""ffmip.camera_mapping without bpy: the re-projection constants against the
closed forms and against the view plane's own pixel centres."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from ffmip.camera_mapping import CameraParams, reprojection, viewplane


def _pixel_centre_points(cam, w, h, ax, ay, depth=3.7):
    """Camera-space points seen at each pixel centre, from the view plane."""
    xmin, xmax, ymin, ymax = viewplane(cam, w, h, ax, ay)
    jj, ii = np.mgrid[0:h, 0:w]
    x = xmin + (ii + 0.5) * (xmax - xmin) / w
    y = ymin + (jj + 0.5) * (ymax - ymin) / h
    if cam.type == "ORTHO":
        return np.stack([x, y, np.full_like(x, -depth)], -1), ii, jj
    t = depth / cam.clip_start  # scale the clip-plane point out along its ray
    return np.stack([x * t, y * t, np.full_like(x, -depth)], -1), ii, jj


CASES = [
    (CameraParams(lens=35, shift_x=0.1, shift_y=-0.05), 48, 32, 1.0, 1.0),
    (CameraParams(lens=50, sensor_fit="VERTICAL", shift_x=-0.2, shift_y=0.1), 48, 32, 1.0, 1.0),
    (CameraParams(lens=28, sensor_fit="HORIZONTAL"), 30, 40, 1.0, 1.0),
    (CameraParams(lens=40), 24, 40, 1.0, 1.5),  # AUTO fits the side that is longer on screen
    (CameraParams(lens=40), 64, 40, 2.0, 1.0),
    (CameraParams(type="ORTHO", ortho_scale=3.0, shift_x=-0.1, shift_y=0.05), 40, 30, 1.0, 1.0),
    (CameraParams(type="ORTHO", ortho_scale=2.5, sensor_fit="VERTICAL"), 30, 36, 1.0, 2.0),
]


@pytest.mark.parametrize("cam,w,h,ax,ay", CASES)
def test_pixel_centres_map_to_texel_centres(cam, w, h, ax, ay):
    points, ii, jj = _pixel_centre_points(cam, w, h, ax, ay)
    uv = reprojection(cam, w, h, ax, ay).uv(points)
    assert np.abs(uv[..., 0] - (ii + 0.5) / w).max() < 1e-12
    assert np.abs(uv[..., 1] - (jj + 0.5) / h).max() < 1e-12


def test_auto_fit_matches_the_closed_form():
    """u = 0.5 - shift_x + k x / -z, v = 0.5 + (k y / -z - shift_y) W / H,
    k = lens / sensor_width (AUTO, W >= H, square pixels)."""
    cam = CameraParams(lens=42.0, sensor_width=36.0, shift_x=0.13, shift_y=-0.07)
    w, h = 64, 40
    p = np.array([[0.3, -0.2, -2.5], [-1.0, 0.7, -4.0]])
    k = cam.lens / cam.sensor_width
    want = np.stack([0.5 - cam.shift_x + k * p[:, 0] / -p[:, 2],
                     0.5 + (k * p[:, 1] / -p[:, 2] - cam.shift_y) * w / h], -1)
    assert np.allclose(reprojection(cam, w, h).uv(p), want, rtol=0, atol=1e-12)


def test_vertical_fit_swaps_the_axes():
    cam = CameraParams(lens=42.0, sensor_height=24.0, sensor_fit="VERTICAL", shift_x=0.13, shift_y=-0.07)
    w, h = 64, 40
    p = np.array([[0.3, -0.2, -2.5]])
    k = cam.lens / cam.sensor_height
    want = [[0.5 + (k * 0.3 / 2.5 - cam.shift_x) * h / w, 0.5 - cam.shift_y + k * -0.2 / 2.5]]
    assert np.allclose(reprojection(cam, w, h).uv(p), want, rtol=0, atol=1e-12)


def test_object_scale_is_undone():
    """The Texture Coordinate node's Object output divides camera space by
    the camera object's scale; the constants multiply it back."""
    for cam in (CameraParams(lens=30, shift_x=0.1), CameraParams(type="ORTHO", ortho_scale=2.0)):
        scale = np.array([2.0, 0.5, 1.5])
        points, ii, jj = _pixel_centre_points(cam, 40, 30, 1.0, 1.0)
        uv = reprojection(cam, 40, 30, object_scale=scale).uv(points / scale)
        assert np.abs(uv[..., 0] - (ii + 0.5) / 40).max() < 1e-12


def test_orthographic_ignores_depth_and_perspective_ignores_distance():
    ortho = reprojection(CameraParams(type="ORTHO", ortho_scale=2.0), 40, 30)
    persp = reprojection(CameraParams(), 40, 30)
    assert not ortho.perspective and persp.perspective
    assert np.allclose(ortho.uv([0.2, 0.1, -1.0]), ortho.uv([0.2, 0.1, -9.0]))
    assert np.allclose(persp.uv([0.2, 0.1, -1.0]), persp.uv([0.6, 0.3, -3.0]))
    assert np.allclose(persp.uv([0.0, 0.0, -1.0]), [0.5, 0.5])


@pytest.mark.parametrize("kwargs,size,message", [
    (dict(type="PANO"), (40, 30), "camera type must be one of"),
    (dict(sensor_fit="FILL"), (40, 30), "sensor_fit must be one of"),
    (dict(lens=0.0), (40, 30), "lens must be a finite number > 0"),
    (dict(sensor_width=math.nan), (40, 30), "sensor_width must be a finite number > 0"),
    (dict(type="ORTHO", ortho_scale=-1.0), (40, 30), "ortho_scale must be"),
    (dict(shift_x=math.inf), (40, 30), "shift_x must be finite"),
    (dict(), (0, 30), "render size must be whole pixels >= 1"),
    (dict(), (40.5, 30), "render size must be whole pixels >= 1"),
])
def test_bad_camera_settings_are_named(kwargs, size, message):
    with pytest.raises(ValueError, match=message):
        reprojection(CameraParams(**kwargs), *size)


def test_bad_scale_and_points_are_named():
    with pytest.raises(ValueError, match="object_scale must be three finite numbers > 0"):
        reprojection(CameraParams(), 40, 30, object_scale=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="pixel aspect x must be"):
        reprojection(CameraParams(), 40, 30, aspect_x=0.0)
    with pytest.raises(ValueError, match=r"points must have shape \(\.\.\., 3\)"):
        reprojection(CameraParams(), 40, 30).uv([[1.0, 2.0]])


def test_imports_without_bpy():
    code = "import sys; sys.modules['bpy'] = None\nimport ffmip.camera_mapping\nprint('ok')"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr
