"""Built-in textures and footprint sets, with no Blender: the standard inputs
of the benchmarks, the table report and the tests.

Footprints are UV quads (N, 4, 2) float64, corners in order around the pixel.
"""

from __future__ import annotations

import math

import numpy as np


# ---- Textures ----------------------------------------------------------------------


def checkerboard(size: int = 1024, squares: int = 16, channels: int = 4) -> np.ndarray:
    """The paper's test texture: ``squares`` x ``squares`` black and white
    squares on a ``size`` x ``size`` float32 texture (alpha 1)."""
    idx = (np.arange(size) * squares) // size
    cells = ((idx[:, None] + idx[None, :]) % 2).astype(np.float32)
    tex = np.repeat(cells[:, :, None], channels, axis=2)
    if channels == 4:
        tex[:, :, 3] = 1.0
    return tex


def value_noise(size: int = 1024, octaves: int = 6, seed: int = 1, channels: int = 4) -> np.ndarray:
    """A photograph-like texture: several octaves of smooth random detail, a
    colour per channel, in [0, 1], float32 (alpha 1). Deterministic in seed."""
    rng = np.random.default_rng(seed)
    tex = np.zeros((size, size, channels), np.float32)
    for o in range(octaves):
        cells = 4 << o
        grid = rng.random((cells + 1, cells + 1, channels)).astype(np.float32)
        grid[-1] = grid[0]
        grid[:, -1] = grid[:, 0]  # tileable
        x = np.linspace(0, cells, size, endpoint=False)
        i = x.astype(int)
        f = (x - i).astype(np.float32)
        f = f * f * (3 - 2 * f)
        rows = grid[i] * (1 - f)[:, None, None] + grid[i + 1] * f[:, None, None]
        layer = rows[:, i] * (1 - f)[None, :, None] + rows[:, i + 1] * f[None, :, None]
        tex += layer * (0.5**o)
    tex /= sum(0.5**o for o in range(octaves))
    if channels == 4:
        tex[:, :, 3] = 1.0
    return tex


# ---- Footprints ------------------------------------------------------------------


def _z_order(points: np.ndarray, bits: int = 10) -> np.ndarray:
    """Indices sorting UV points (N, 2) in [0, 1) along a Z (Morton) curve."""
    cells = np.clip((points * (1 << bits)).astype(np.int64), 0, (1 << bits) - 1)
    code = np.zeros(len(points), np.int64)
    for b in range(bits):
        code |= ((cells[:, 0] >> b) & 1) << (2 * b) | ((cells[:, 1] >> b) & 1) << (2 * b + 1)
    return np.argsort(code, kind="stable")


def rectangles(n: int, size_texels, aspect: float, tex_size: int, seed: int = 0) -> np.ndarray:
    """n rotated rectangles (parallelogram footprints of an affine pixel) at
    random centres: minor side ``size_texels`` (a number or (lo, hi) for a
    log-uniform range) in level-0 texels, major side ``aspect`` times that.
    They come ordered along a Z curve of their centres, as a renderer's tiles
    would visit them, so timings see a renderer's memory coherence rather
    than one cache miss per pixel."""
    rng = np.random.default_rng(seed)
    if np.isscalar(size_texels):
        minor = np.full(n, float(size_texels))
    else:
        lo, hi = size_texels
        minor = np.exp(rng.uniform(math.log(lo), math.log(hi), n))
    major = minor * aspect
    theta = rng.uniform(0, math.pi, n)
    centre = rng.uniform(0, 1, (n, 2))
    order = _z_order(centre)
    centre, minor, major, theta = centre[order], minor[order], major[order], theta[order]
    ax = np.stack([np.cos(theta), np.sin(theta)], 1) * (major / tex_size / 2)[:, None]
    ay = np.stack([-np.sin(theta), np.cos(theta)], 1) * (minor / tex_size / 2)[:, None]
    return np.stack([centre - ax - ay, centre + ax - ay, centre + ax + ay, centre - ax + ay], 1)


def plane_view(
    width: int = 600,
    height: int = 600,
    *,
    fov_deg: float = 60.0,
    pitch_deg: float = 20.0,
    camera_height: float = 0.15,
    tile: float = 1.0,
    max_distance: float = 40.0,
):
    """Footprints of a pinhole camera looking at the textured ground plane
    z = 0 (one texture tile per ``tile`` world units), ``pitch_deg`` below
    the horizon: the paper's checkerboard scene, analytically.

    Returns (quads, mask): quads (H, W, 4, 2) float64 UV corners of each pixel
    (row 0 at the bottom of the image), mask (H, W) bool, True where all four
    corner rays hit the plane within ``max_distance``.
    """
    t = math.tan(math.radians(fov_deg) / 2)
    p = math.radians(pitch_deg)
    forward = np.array([0.0, math.cos(p), -math.sin(p)])
    up = np.array([0.0, math.sin(p), math.cos(p)])
    right = np.array([1.0, 0.0, 0.0])
    xs = (2 * np.arange(width + 1) / width - 1) * t * width / height
    ys = (2 * np.arange(height + 1) / height - 1) * t
    d = forward + xs[None, :, None] * right + ys[:, None, None] * up  # (H+1, W+1, 3) corner rays
    dz = d[..., 2]
    hit = dz < -1e-9
    s = np.where(hit, camera_height / np.where(hit, -dz, 1.0), 0.0)
    px, py = s * d[..., 0], s * d[..., 1]
    hit &= np.hypot(px, py) < max_distance
    uv = np.stack([px / tile + 0.5, py / tile], -1)
    quads = np.stack([uv[:-1, :-1], uv[:-1, 1:], uv[1:, 1:], uv[1:, :-1]], 2)
    mask = hit[:-1, :-1] & hit[:-1, 1:] & hit[1:, 1:] & hit[1:, :-1]
    quads = np.where(mask[..., None, None], quads, 0.0)
    return quads, mask


def standard_sets(tex_size: int = 1024, n: int = 40000, seed: int = 7) -> dict[str, np.ndarray]:
    """The benchmark's footprint sets, each (N, 4, 2): isotropic squares,
    4:1 and 16:1 rectangles (minor side 1..16 texels, random angle), and the
    600 x 600 grazing plane's visible pixels."""
    plane, mask = plane_view()
    return {
        "isotropic": rectangles(n, (1.0, 32.0), 1.0, tex_size, seed),
        "aniso_4": rectangles(n, (1.0, 16.0), 4.0, tex_size, seed + 1),
        "aniso_16": rectangles(n, (1.0, 16.0), 16.0, tex_size, seed + 2),
        "grazing_plane": plane[mask],
    }
