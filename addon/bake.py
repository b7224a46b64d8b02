"""Baking a camera view with every filter mode, and writing what it gives,
with no Blender: the half of the bake that ``ffmip.blender.bake`` hands its
footprints to, usable on any (quads, mask) such as ``synthetic.plane_view``.

Per mode and frame it writes, under ``out/<mode>/``:

- ``frame_NNNN.exr``: float32 RGBA, ZIP-compressed scanline OpenEXR,
  scene-linear colour, alpha = the footprint mask;
- ``frame_NNNN.png``: 8-bit sRGB preview of the same, alpha = mask
  (both written by ``ffmip.io`` through OpenImageIO);
- ``stats.json``: per frame the wall time, texels per pixel, the MIP level
  histogram (pixels per whole level, finest first) and the path distribution (for ffm_adaptive: the paper's table,
  pixels by trilinear, by FFM with M texels, by two windows up to 2 M).

Every file is written to a temporary name in its folder and renamed into
place, so an interrupted bake leaves no half file. The same arguments give
the same bytes, except the ``timing`` entries of stats.json (set
``timing=False`` to write them as null and get identical bytes throughout).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from . import api, io
from ._native import Path as PathCode

PATH_NAMES = {int(v): name for name, v in PathCode.__members__.items()}


class BakeError(ValueError):
    """A bake cannot run as asked; the message says why."""


# ---- Filtering and statistics -----------------------------------------------------


def view_stats(result: api.FilterResult, mask: np.ndarray, seconds: float | None, *, mode: str, frame: int) -> dict:
    """The statistics of one mode on one frame (masked pixels only)."""
    n = int(mask.sum())
    level = result.level
    paths = np.bincount(result.path.astype(np.int64), minlength=256)
    stats = {
        "frame": int(frame),
        "pixels": int(mask.size),
        "pixels_filtered": n,
        "texels_per_pixel": round(float(result.texels.mean()) if n else 0.0, 6),
        "texels_max": int(result.texels.max()) if n else 0,
        "level_mean": round(float(level.mean()) if n else 0.0, 6),
        "level_histogram": [int(v) for v in np.bincount(np.floor(level).astype(np.int64))] if n else [],
        "paths": {PATH_NAMES.get(k, str(k)): int(v) for k, v in enumerate(paths) if v},
        "timing": {"filter_s": round(seconds, 6)} if seconds is not None else None,
    }
    if mode == "ffm_adaptive":
        counts = {
            "trilinear": int(paths[int(PathCode.TRILINEAR)]),
            "bilinear": int(paths[int(PathCode.BILINEAR)]),
            "ffm": int(paths[int(PathCode.FFM)]),
            "ffm_two_windows": int(paths[int(PathCode.FFM_TWO_WINDOWS)]),
        }
        counts["other"] = n - sum(counts.values())
        stats["path_distribution"] = {
            "pixels_filtered": n,
            **counts,
            "fractions": {k: round(v / n, 6) if n else 0.0 for k, v in counts.items()},
        }
    return stats


def filter_view(mip: api.MipMap, quads: np.ndarray, mask: np.ndarray, mode: str, **options):
    """Filters the masked pixels of a view. Returns (rgba (H, W, 4) float32
    with alpha = mask, FilterResult of the masked pixels, seconds)."""
    mask = np.asarray(mask, bool)
    t0 = time.perf_counter()
    res = api.filter(mip, quads[mask], mode, **options)
    seconds = time.perf_counter() - t0
    h, w = mask.shape
    rgba = np.zeros((h, w, 4), np.float32)
    c = res.colors.shape[-1]
    rgba[mask, :3] = res.colors[:, :3] if c >= 3 else res.colors[:, :1]
    rgba[mask, 3] = 1.0
    return rgba, res, seconds


def rmse(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    """Root mean square difference of the colour channels over the mask."""
    m = np.asarray(mask, bool)
    if not m.any():
        return 0.0
    d = a[m, :3].astype(np.float64) - b[m, :3]
    return float(np.sqrt(np.mean(d * d)))


def frame_name(frame: int) -> str:
    return f"frame_{frame:04d}"


def write_frame(out_dir, mode: str, frame: int, rgba: np.ndarray) -> list[Path]:
    """Writes ``out/<mode>/frame_NNNN.exr`` and ``.png``; returns the paths."""
    base = Path(out_dir) / mode / frame_name(frame)
    exr, png = base.with_suffix(".exr"), base.with_suffix(".png")
    io.write_exr(exr, rgba)
    io.write_png(png, rgba)
    return [exr, png]


def write_stats(out_dir, mode: str, header: dict, frames: list[dict]) -> Path:
    """Writes ``out/<mode>/stats.json``: ``header`` (mode, options, texture)
    and the per-frame statistics."""
    path = Path(out_dir) / mode / "stats.json"
    doc = dict(header, mode=mode, frames=frames)
    io.atomic_write(path, (json.dumps(doc, indent=2, sort_keys=True) + "\n").encode())
    return path


def check_modes(modes) -> list[str]:
    if isinstance(modes, str):
        modes = [m.strip() for m in modes.split(",") if m.strip()]
    modes = list(modes)
    if not modes:
        raise BakeError("no modes given")
    if modes == ["all"]:
        return list(api.MODES)
    bad = [m for m in modes if m not in api.MODES]
    if bad:
        raise BakeError(f"unknown mode(s) {', '.join(bad)}; choose from {', '.join(api.MODES)} or all")
    return list(dict.fromkeys(modes))
