"""A camera's view plane and the re-projection of camera-space points onto
its rendered image, bpy-free.

The camera is anything with Blender's camera attributes (a
``bpy.types.Camera`` or a :class:`CameraParams`): ``type`` ("PERSP" or
"ORTHO"), ``lens`` and ``sensor_width``/``sensor_height`` (mm),
``sensor_fit`` ("AUTO", "HORIZONTAL", "VERTICAL"), ``shift_x``/``shift_y``
(fractions of the fitted sensor side), ``ortho_scale`` and ``clip_start``.

:func:`viewplane` is Blender's ``BKE_camera_params_compute_viewplane`` (zoom
1, no render border); ``ffmip.blender.scene_footprints`` builds its rays from
it, and :func:`reprojection` inverts it, so the footprints and the Footprint
Texture node's camera lookup agree on every pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SENSOR_FITS = ("AUTO", "HORIZONTAL", "VERTICAL")
CAMERA_TYPES = ("PERSP", "ORTHO")


@dataclass(frozen=True)
class CameraParams:
    """A camera's projection settings, named and in the units Blender uses
    (lens and sensor in mm, shift in fractions of the fitted sensor side,
    ortho_scale and clip_start in scene units)."""

    type: str = "PERSP"
    lens: float = 50.0
    sensor_width: float = 36.0
    sensor_height: float = 24.0
    sensor_fit: str = "AUTO"
    shift_x: float = 0.0
    shift_y: float = 0.0
    ortho_scale: float = 6.0
    clip_start: float = 0.1


def check_camera(cam, width: int, height: int, aspect_x: float, aspect_y: float) -> None:
    """Raises ValueError naming the first setting :func:`viewplane` cannot
    use: an unsupported type or fit, a non-positive or non-finite lens,
    sensor, ortho scale, clip start, pixel aspect, or a size under 1 pixel."""
    if cam.type not in CAMERA_TYPES:
        raise ValueError(f"camera type must be one of {CAMERA_TYPES}, got {cam.type!r} (panoramic cameras have no view plane)")
    if cam.sensor_fit not in SENSOR_FITS:
        raise ValueError(f"sensor_fit must be one of {SENSOR_FITS}, got {cam.sensor_fit!r}")
    positive = {"pixel aspect x": aspect_x, "pixel aspect y": aspect_y}
    if cam.type == "ORTHO":
        positive["ortho_scale"] = cam.ortho_scale
    else:
        positive.update(lens=cam.lens, sensor_width=cam.sensor_width, sensor_height=cam.sensor_height,
                        clip_start=cam.clip_start)
    for name, value in positive.items():
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    for name, value in (("shift_x", cam.shift_x), ("shift_y", cam.shift_y)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    if isinstance(width, bool) or isinstance(height, bool) or int(width) != width or int(height) != height \
            or width < 1 or height < 1:
        raise ValueError(f"render size must be whole pixels >= 1, got {width!r} x {height!r}")


def fitted_axis(cam, width: int, height: int, aspect_x: float, aspect_y: float) -> str:
    """ "HORIZONTAL" or "VERTICAL": the image side the sensor spans; AUTO
    takes the longer side in display units (pixels times pixel aspect)."""
    if cam.sensor_fit != "AUTO":
        return cam.sensor_fit
    return "HORIZONTAL" if aspect_x * width >= aspect_y * height else "VERTICAL"


def viewplane(cam, width: int, height: int, aspect_x: float, aspect_y: float):
    """(xmin, xmax, ymin, ymax) of the view plane at distance clip_start
    (perspective) or in camera units (orthographic), for a ``width`` x
    ``height`` pixel render (after the resolution percentage) with pixel
    aspect ``aspect_x`` : ``aspect_y``."""
    ycor = aspect_y / aspect_x
    if cam.type == "ORTHO":
        pixsize = cam.ortho_scale
    else:
        sensor = cam.sensor_height if cam.sensor_fit == "VERTICAL" else cam.sensor_width
        pixsize = sensor * cam.clip_start / cam.lens
    viewfac = width if fitted_axis(cam, width, height, aspect_x, aspect_y) == "HORIZONTAL" else ycor * height
    pixsize /= viewfac
    dx, dy = cam.shift_x * viewfac, cam.shift_y * viewfac
    return (
        (-0.5 * width + dx) * pixsize,
        (0.5 * width + dx) * pixsize,
        (-0.5 * ycor * height + dy) * pixsize,
        (0.5 * ycor * height + dy) * pixsize,
    )


@dataclass(frozen=True)
class Reprojection:
    """Camera-object space -> the rendered image's (u, v), both in [0, 1]
    over the frame, u right, v up:

        w = -z if perspective else 1
        u = scale[0] * x / w + offset[0]
        v = scale[1] * y / w + offset[1]

    (x, y, z) is what Blender's Texture Coordinate node gives as Object
    output with the camera as object (camera space divided by the camera
    object's scale; the scale is folded into ``scale``). A point seen at the
    centre of pixel (column i, row j) maps to ((i + 0.5) / width,
    (j + 0.5) / height)."""

    scale: tuple[float, float]
    offset: tuple[float, float]
    perspective: bool

    def uv(self, points) -> np.ndarray:
        """(..., 2) float64 (u, v) of (..., 3) camera-object-space points."""
        p = np.asarray(points, np.float64)
        if p.shape[-1:] != (3,):
            raise ValueError(f"points must have shape (..., 3), got {p.shape}")
        w = -p[..., 2] if self.perspective else np.ones(p.shape[:-1])
        return np.stack([self.scale[0] * p[..., 0] / w + self.offset[0],
                         self.scale[1] * p[..., 1] / w + self.offset[1]], axis=-1)


def reprojection(cam, width: int, height: int, aspect_x: float = 1.0, aspect_y: float = 1.0,
                 object_scale=(1.0, 1.0, 1.0)) -> Reprojection:
    """The :class:`Reprojection` of camera ``cam`` rendering ``width`` x
    ``height`` pixels (after the resolution percentage) with pixel aspect
    ``aspect_x`` : ``aspect_y``. ``object_scale`` is the camera object's
    world scale (lengths of its matrix's axis columns): Blender ignores it
    for the view, but the Texture Coordinate node's Object output divides by
    it. Raises ValueError for settings Blender cannot render (see
    :func:`check_camera`) or a scale that is not finite and > 0."""
    check_camera(cam, width, height, aspect_x, aspect_y)
    sx, sy, sz = (float(s) for s in object_scale)
    if not all(math.isfinite(s) and s > 0 for s in (sx, sy, sz)):
        raise ValueError(f"object_scale must be three finite numbers > 0, got {tuple(object_scale)!r}")
    xmin, xmax, ymin, ymax = viewplane(cam, width, height, aspect_x, aspect_y)
    perspective = cam.type == "PERSP"
    # Perspective: the view plane lies at distance clip_start, where x / -z
    # is scaled by clip_start; scale then enters as x_cam / -z_cam = (sx / sz) x / -z.
    depth, fx, fy = (cam.clip_start, sx / sz, sy / sz) if perspective else (1.0, sx, sy)
    return Reprojection(
        scale=(depth * fx / (xmax - xmin), depth * fy / (ymax - ymin)),
        offset=(-xmin / (xmax - xmin), -ymin / (ymax - ymin)),
        perspective=perspective,
    )
