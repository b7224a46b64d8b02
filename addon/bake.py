"""Baking a camera view with every filter mode, and writing what it gives,
with no Blender: the half of the bake that ``ffmip.blender.bake`` hands its
footprints to, usable on any (quads, mask) such as ``synthetic.plane_view``.

Per mode and frame it writes, under ``out/<mode>/``:

- ``frame_NNNN.exr``: float32 RGBA, ZIP-compressed scanline OpenEXR,
  scene-linear colour, alpha = the footprint mask;
- ``frame_NNNN.png``: 8-bit sRGB preview of the same, alpha = mask
  (both written by ``ffmip.io`` through OpenImageIO);
- ``stats.json``: the options it ran with (:func:`stats_header`: every
  ``ffmip.FilterOptions`` field, the wrap and UV map, so
  :func:`options_from_stats` re-runs it) and per frame the wall time,
  texels per pixel, the MIP level histogram (pixels per whole level, finest first) and the path distribution (for ffm_adaptive: the paper's table,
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
from ._native import FilterPath
from ._version import __version__
from .errors import BakeError, Error
from .options import FilterOptions

PATH_NAMES = {int(v): name for name, v in FilterPath.__members__.items()}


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
            "trilinear": int(paths[int(FilterPath.TRILINEAR)]),
            "bilinear": int(paths[int(FilterPath.BILINEAR)]),
            "ffm": int(paths[int(FilterPath.FFM)]),
            "ffm_two_windows": int(paths[int(FilterPath.FFM_TWO_WINDOWS)]),
        }
        counts["other"] = n - sum(counts.values())
        stats["path_distribution"] = {
            "pixels_filtered": n,
            **counts,
            "fractions": {k: round(v / n, 6) if n else 0.0 for k, v in counts.items()},
        }
    return stats


def filter_view(mip: api.MipMap, quads: np.ndarray, mask: np.ndarray, options: FilterOptions | str, /, **fields):
    """Filters the masked pixels of a view (quads (H, W, 4, 2), mask (H, W))
    with ``options`` (a FilterOptions or a mode name) and ``fields`` as
    :func:`ffmip.filter` takes them. Returns (rgba (H, W, 4) float32 with
    alpha = mask, FilterResult of the masked pixels, seconds)."""
    mask = np.asarray(mask, bool)
    t0 = time.perf_counter()
    res = api.filter(mip, quads[mask], options, **fields)
    seconds = time.perf_counter() - t0
    h, w = mask.shape
    rgba = np.zeros((h, w, 4), np.float32)
    c = res.colors.shape[-1]
    rgba[mask, :3] = res.colors[:, :3] if c >= 3 else res.colors[:, :1]
    rgba[mask, 3] = 1.0
    return rgba, res, seconds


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


def stats_header(options: FilterOptions, *, wrap: str, uv_map: str | None, **fields) -> dict:
    """What a mode's ``stats.json`` holds besides its frames: the ffmip
    version, ``options`` (every FilterOptions field, ``options.to_dict()``),
    ``wrap`` and ``uv_map`` (None: each mesh's active render UV map), and
    ``fields`` (texture, scene, camera, ...)."""
    return dict(fields, ffmip=__version__, options=options.to_dict(), wrap=wrap, uv_map=uv_map)


def options_from_stats(path) -> tuple[FilterOptions, dict]:
    """The options a bake ran with, read from one of its ``stats.json``
    files: (FilterOptions, whose ``mode`` is that file's, {"wrap", "uv_map"}),
    to re-run it.

    Raises:
        BakeError: the file cannot be read, is not JSON, or holds no valid
            options (the message says which and why).
    """
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise BakeError(f"cannot read bake statistics {str(path)!r}: {e}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("options"), dict):
        raise BakeError(f"{str(path)!r} is not a bake's stats.json (it has no options)")
    try:
        options = FilterOptions.from_dict(doc["options"])
    except Error as e:
        raise BakeError(f"{str(path)!r}: {e}") from None
    return options, {"wrap": doc.get("wrap"), "uv_map": doc.get("uv_map")}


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
