"""The native camera-view rasteriser (ffmip._native.rasterize), without
Blender: hand-made cameras and triangles against exact geometry."""

from __future__ import annotations

import numpy as np
import pytest

from ffmip import _native


def perspective(w, h, half_w=0.5, near=0.1, far=100.0):
    """Camera at the origin looking down -z; the view plane at distance 1
    spans x in [-half_w, half_w], y in proportion to the image."""
    half_h = half_w * h / w
    xmin, xmax, ymin, ymax = -half_w * near, half_w * near, -half_h * near, half_h * near
    origin = np.array([[xmin, ymin, -near], [(xmax - xmin) / w, 0, 0], [0, (ymax - ymin) / h, 0]])
    direction = origin * (far / near - 1)
    proj = np.array([
        [2 * near / (xmax - xmin), 0, (xmax + xmin) / (xmax - xmin), 0],
        [0, 2 * near / (ymax - ymin), (ymax + ymin) / (ymax - ymin), 0],
        [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
        [0, 0, -1, 0],
    ])
    return np.vstack([origin, direction]), proj, near, far


def ray(rays, x, y):
    x, y = np.asarray(x, float)[..., None], np.asarray(y, float)[..., None]
    return rays[0] + x * rays[1] + y * rays[2], rays[3] + x * rays[4] + y * rays[5]


def quad_plane(C, A, B, size=10.0):
    """Two triangles covering C + s A + t B, s, t in [-size, size], with UV (s, t)."""
    st = np.array([[-size, -size], [size, -size], [size, size], [-size, size]])
    P = C + st[:, :1] * A + st[:, 1:] * B
    tris = [(0, 1, 2), (0, 2, 3)]
    return np.array([[P[i] for i in t] for t in tris]), np.array([[st[i] for i in t] for t in tris])


def analytic(rays, w, h, C, A, B):
    xs, ys = np.meshgrid(np.arange(w + 1), np.arange(h + 1))
    o, d = ray(rays, xs, ys)
    n = np.cross(A, B)
    t = ((C - o) @ n) / (d @ n)
    p = o + t[..., None] * d - C
    G = np.array([[A @ A, A @ B], [A @ B, B @ B]])
    uv = np.linalg.solve(G, np.stack([p @ A, p @ B], -1)[..., None])[..., 0]
    return np.stack([uv[:-1, :-1], uv[:-1, 1:], uv[1:, 1:], uv[1:, :-1]], 2), t


def run(rays, proj, near, far, P, U, w, h, objects=None, threads=0):
    objects = np.zeros(len(P), np.int32) if objects is None else np.asarray(objects, np.int32)
    q, m, o, t, c, uv = _native.rasterize(w, h, rays, proj, near, far, np.ascontiguousarray(P, float),
                                          np.ascontiguousarray(U, float), objects, threads)
    return dict(quads=q, mask=m.astype(bool), object=o, triangle=t, clipped=c.astype(bool), uv=uv)


def test_tilted_plane_matches_exact_projection():
    w, h = 64, 48
    rays, proj, near, far = perspective(w, h)
    C = np.array([0.2, -0.1, -4.0])
    A = np.array([0.9, 0.1, 0.3]) / 3
    B = np.array([-0.1, 0.8, 0.5]) / 3
    P, U = quad_plane(C, A, B, size=20)
    r = run(rays, proj, near, far, P, U, w, h)
    truth, _ = analytic(rays, w, h, C, A, B)
    assert r["mask"].all()
    assert np.abs(r["quads"] - truth).max() < 1e-9
    # Centre UVs: the plane point of the centre ray.
    xs, ys = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    o, d = ray(rays, xs, ys)
    n = np.cross(A, B)
    p = o + (((C - o) @ n) / (d @ n))[..., None] * d - C
    G = np.array([[A @ A, A @ B], [A @ B, B @ B]])
    centre = np.linalg.solve(G, np.stack([p @ A, p @ B], -1)[..., None])[..., 0]
    assert np.abs(r["uv"] - centre).max() < 1e-9


def test_nearest_triangle_wins_and_ties_go_to_the_lower_index():
    w, h = 16, 16
    rays, proj, near, far = perspective(w, h)
    far_P, far_U = quad_plane(np.array([0, 0, -6.0]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
    near_P, near_U = quad_plane(np.array([0, 0, -3.0]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), size=0.5)
    P = np.concatenate([far_P, near_P])
    U = np.concatenate([far_U, near_U + 100])
    r = run(rays, proj, near, far, P, U, w, h, objects=[0, 0, 1, 1])
    inner = r["object"] == 1
    assert inner.any() and (~inner).any()
    assert (r["uv"][inner] > 99).all() and (r["uv"][~inner] < 99).all()
    # The same plane twice: the first copy is kept everywhere.
    r2 = run(rays, proj, near, far, np.concatenate([far_P, far_P]), np.concatenate([far_U, far_U]), w, h)
    assert (r2["triangle"] < 2).all()


def test_triangle_through_the_near_plane_and_behind_the_camera():
    """A ground plane under the camera reaches behind it: its triangles cross
    the near plane, and the pixels below the horizon still see it."""
    w, h = 40, 30
    rays, proj, near, far = perspective(w, h, far=50.0)
    C = np.array([0.0, -0.3, 0.0])  # y = -0.3 plane (the floor), camera looking along -z
    A, B = np.array([1.0, 0, 0]), np.array([0, 0, -1.0])
    P, U = quad_plane(C, A, B, size=200)
    assert (P[..., 2] > 0).any() and (P[..., 2] < -far).any()
    r = run(rays, proj, near, far, P, U, w, h)
    truth, t = analytic(rays, w, h, C, A, B)
    assert r["mask"][: h // 2].all() and not r["mask"][h // 2 :].any()  # below / above the horizon
    ok = r["mask"] & ~r["clipped"]
    assert ok.sum() > 0.4 * w * h
    assert np.abs(r["quads"][ok] - truth[ok]).max() < 1e-9 * (1 + np.abs(truth[ok]).max())


def test_corners_past_the_far_plane_are_pulled_in():
    w, h = 40, 30
    rays, proj, near, far = perspective(w, h, far=10.0)
    C = np.array([0.0, -0.3, 0.0])
    A, B = np.array([1.0, 0, 0]), np.array([0, 0, -1.0])
    P, U = quad_plane(C, A, B, size=200)
    r = run(rays, proj, near, far, P, U, w, h)
    assert r["clipped"].any()
    q = r["quads"][r["clipped"]]
    assert np.isfinite(q).all()
    # Pulled-in corners lie on the plane no farther than the far plane: UV v = -z <= far.
    assert q[..., 1].max() <= far + 1e-6
    assert q[..., 1].max() > far - 1e-6  # ... and right up to it (the bisection's bound)
    assert not (r["clipped"] & ~r["mask"]).any()


def test_orthographic_rays():
    w, h = 20, 10
    near, far = 0.1, 50.0
    rays = np.array([[-2.0, -1.0, -near], [0.2, 0, 0], [0, 0.2, 0], [0, 0, near - far], [0, 0, 0], [0, 0, 0]])
    proj = np.array([[0.5, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, -2 / (far - near), -(far + near) / (far - near)], [0, 0, 0, 1.0]])
    C, A, B = np.array([0.0, 0.0, -5.0]), np.array([0.7, 0.0, 0.7]), np.array([0.0, 1.0, 0.0])
    P, U = quad_plane(C, A, B, size=10)
    r = run(rays, proj, near, far, P, U, w, h)
    truth, _ = analytic(rays, w, h, C, A, B)
    assert r["mask"].all() and np.abs(r["quads"] - truth).max() < 1e-9


def test_thread_count_does_not_change_anything():
    w, h = 50, 37
    rays, proj, near, far = perspective(w, h)
    rng = np.random.default_rng(4)
    P = rng.uniform(-2, 2, (300, 3, 3)) + np.array([0, 0, -6.0])
    U = rng.uniform(0, 1, (300, 3, 2))
    a = run(rays, proj, near, far, P, U, w, h, threads=1)
    b = run(rays, proj, near, far, P, U, w, h, threads=4)
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_degenerate_and_non_finite_triangles_are_skipped():
    w, h = 8, 8
    rays, proj, near, far = perspective(w, h)
    P = np.array([[[0, 0, -3.0], [1, 1, -3.0], [2, 2, -3.0]], [[np.nan, 0, -3], [1, 0, -3], [0, 1, -3]]])
    r = run(rays, proj, near, far, P, np.zeros((2, 3, 2)), w, h)
    assert not r["mask"].any() and (r["triangle"] == -1).all() and not r["quads"].any()
    empty = run(rays, proj, near, far, np.zeros((0, 3, 3)), np.zeros((0, 3, 2)), w, h)
    assert not empty["mask"].any()


def test_bad_arguments_raise():
    rays, proj, near, far = perspective(4, 4)
    P, U = np.zeros((1, 3, 3)), np.zeros((1, 3, 2))
    O = np.zeros(1, np.int32)
    with pytest.raises(ValueError, match="uvs must be"):
        _native.rasterize(4, 4, rays, proj, near, far, P, np.zeros((2, 3, 2)), O)
    with pytest.raises(ValueError, match="clip_start < clip_end"):
        _native.rasterize(4, 4, rays, proj, 1.0, 0.5, P, U, O)
    with pytest.raises(ValueError, match="render size"):
        _native.rasterize(0, 4, rays, proj, near, far, P, U, O)
    with pytest.raises(ValueError, match="rays must be"):
        _native.rasterize(4, 4, rays[:5], proj, near, far, P, U, O)
