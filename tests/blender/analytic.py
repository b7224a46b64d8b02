"""Independent ground truth for the footprint tests: Blender's camera model
written out per case in double precision, and exact ray-plane intersection
for planar meshes whose UV is affine in position."""

from __future__ import annotations

import numpy as np


def camera_pose(cam_obj) -> np.ndarray:
    """Camera-to-world 4x4 from the stored (float32) matrix, scale removed."""
    m = np.array(cam_obj.matrix_world, float)
    m[:3, :3] /= np.linalg.norm(m[:3, :3], axis=0)
    return m


def view_rect(cam, width, height, ax=1.0, ay=1.0):
    """The view rectangle (left, right, bottom, top) at distance 1 in front of
    a perspective camera, or in world units for an orthographic one.

    Blender's rules, as the manual states them: the fitted side (AUTO: the
    longer one, counting pixel aspect) spans sensor/lens (perspective) or
    ortho_scale (orthographic); shift moves the rectangle by that many fitted
    side lengths."""
    w, h = width * ax, height * ay  # image size in square units
    fit = cam.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if w >= h else "VERTICAL"
    if cam.type == "ORTHO":
        span = cam.ortho_scale
    else:
        sensor = cam.sensor_height if cam.sensor_fit == "VERTICAL" else cam.sensor_width
        span = sensor / cam.lens
    if fit == "HORIZONTAL":
        sx = span
        sy = span * h / w
        side = sx
    else:
        sy = span
        sx = span * w / h
        side = sy
    cx, cy = cam.shift_x * side, cam.shift_y * side
    return cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2


def pixel_rays(cam_obj, width, height, x, y, ax=1.0, ay=1.0):
    """World-space ray origins and directions through pixel points (x, y)
    (x right, y up, in pixels)."""
    cam = cam_obj.data
    l, r, b, t = view_rect(cam, width, height, ax, ay)
    X = l + (r - l) * np.asarray(x, float) / width
    Y = b + (t - b) * np.asarray(y, float) / height
    pose = camera_pose(cam_obj)
    if cam.type == "ORTHO":
        o = np.stack([X, Y, np.zeros_like(X)], -1)
        d = np.broadcast_to(np.array([0.0, 0.0, -1.0]), o.shape)
    else:
        o = np.zeros(X.shape + (3,))
        d = np.stack([X, Y, -np.ones_like(X)], -1)
    return o @ pose[:3, :3].T + pose[:3, 3], d @ pose[:3, :3].T


def plane_uv_map(ob, uv_map=None):
    """(C, A, B): world point C where UV is (0, 0) and the world vectors A, B
    per unit u and v, for a planar mesh with UV affine in position (from its
    first triangle); ``uv_map`` by name, default the active render map."""
    me = ob.data
    me.calc_loop_triangles()
    tri = me.loop_triangles[0]
    mw = np.array(ob.matrix_world, float)
    P = np.array([tuple(me.vertices[v].co) for v in tri.vertices], float) @ mw[:3, :3].T + mw[:3, 3]
    uvl = me.uv_layers[uv_map] if uv_map else next(l for l in me.uv_layers if l.active_render)
    U = np.array([tuple(uvl.data[k].uv) for k in tri.loops], float)
    # P_i = C + U_i[0] A + U_i[1] B for the three corners.
    M = np.column_stack([np.ones(3), U])
    sol = np.linalg.solve(M, P)
    return sol[0], sol[1], sol[2]


def corner_uvs(cam_obj, plane, width, height, ax=1.0, ay=1.0, uv_map=None):
    """(H, W, 4, 2) UV of every pixel's corners on the (infinite) plane."""
    C, A, B = plane_uv_map(plane, uv_map)
    xs, ys = np.meshgrid(np.arange(width + 1), np.arange(height + 1))
    o, d = pixel_rays(cam_obj, width, height, xs, ys, ax, ay)
    n = np.cross(A, B)
    lam = ((C - o) @ n) / (d @ n)
    p = o + lam[..., None] * d - C
    G = np.array([[A @ A, A @ B], [A @ B, B @ B]])
    uv = np.linalg.solve(G, np.stack([p @ A, p @ B], -1)[..., None])[..., 0]
    quads = np.stack([uv[:-1, :-1], uv[:-1, 1:], uv[1:, 1:], uv[1:, :-1]], 2)
    return quads
