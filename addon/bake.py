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

A mode's folder is ffmip's when it holds ffmip's stats.json (written before
the folder's first frame): only there does a bake overwrite or remove frame
files (:func:`earlier_bake`, :func:`clean_output`), and a frame counts as
finished when stats.json lists it and both its files exist.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import api, io
from .io.files import temporary_target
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
    alpha = mask, FilterResult of the masked pixels, seconds: the wall time
    of the filter call)."""
    mask = np.asarray(mask, bool)
    return filter_selected(mip, quads[mask], mask, options, **fields)


def filter_selected(mip: api.MipMap, selected: np.ndarray, mask: np.ndarray, options: FilterOptions | str, /,
                    **fields):
    """:func:`filter_view` for a caller that has gathered the masked pixels'
    quads already (selected (N, 4, 2), N = mask.sum(), in the mask's row-major
    order): a bake filters one view in several modes and gathers it once."""
    mask = np.asarray(mask, bool)
    if len(selected) != np.count_nonzero(mask):
        raise ValueError(f"selected holds {len(selected)} quads; the mask selects {np.count_nonzero(mask)} pixels")
    # The caller gathered the quads before: seconds measure the filter alone.
    t0 = time.perf_counter()
    res = api.filter(mip, selected, options, **fields)
    seconds = time.perf_counter() - t0
    h, w = mask.shape
    rgba = np.zeros((h, w, 4), np.float32)
    c = res.colors.shape[-1]
    rgba[mask, :3] = res.colors[:, :3] if c >= 3 else res.colors[:, :1]
    rgba[mask, 3] = 1.0
    return rgba, res, seconds


def frame_name(frame: int) -> str:
    return f"frame_{frame:04d}"


STATS_NAME = "stats.json"
FRAME_SUFFIXES = (".exr", ".png")
_FRAME_FILE = re.compile(r"frame_(-?\d+)\.(?:exr|png)")


def _is_ours(name: str) -> bool:
    """Whether ``name`` is one a bake writes in a mode folder: a frame file,
    stats.json, or a temporary of either."""
    target = temporary_target(name) or name
    return target == STATS_NAME or frame_of_file(target) is not None


def frame_of_file(name: str) -> int | None:
    """The frame number of a frame file's name (``frame_0007.exr`` -> 7), or
    None for any other name."""
    m = _FRAME_FILE.fullmatch(name)
    return int(m.group(1)) if m else None


def describe_frames(frames) -> str:
    """Frame numbers as ranges, for messages: [1, 2, 3, 7] -> '1-3, 7'."""
    runs, frames = [], sorted(frames)
    for f in frames:
        if runs and f == runs[-1][1] + 1:
            runs[-1][1] = f
        else:
            runs.append([f, f])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


def check_output_folder(out, modes) -> Path:
    """Refuses, before any work, an output folder the bake cannot write:
    empty, an existing file or under one, ``out/<mode>`` a file, or a
    folder this process cannot create files in (tried with a temporary file
    in ``out/<mode>`` where it exists, else the nearest existing folder
    above; nothing is created but that probe). Returns ``Path(out)``.

    Raises:
        BakeError: saying which folder and why.
    """
    if out is None or not str(out).strip():
        raise BakeError("the output folder is empty: name one (the current folder is never assumed)")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise BakeError(f"the output folder {str(out)!r} is an existing file")
    existing = out
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise BakeError(f"the output folder {str(out)!r} lies under the file {str(existing)!r}")
    probes = {existing}
    for mode in modes:
        folder = out / mode
        if folder.exists():
            if not folder.is_dir():
                raise BakeError(f"{str(folder)!r}, where mode {mode}'s files go, is a file")
            probes.add(folder)
    for folder in sorted(probes):
        try:
            fd, probe = tempfile.mkstemp(prefix=".ffmip-probe-", dir=folder)
            os.close(fd)
            os.unlink(probe)
        except OSError as e:
            raise BakeError(f"cannot write into {str(folder)!r} (for the output folder {str(out)!r}): "
                            f"{e.strerror or e}") from None
    return out


@dataclass
class EarlierBake:
    """What an earlier bake left in ``out/<mode>/`` (:func:`earlier_bake`).

    folder; stats: its stats.json (a dict), None where it has none;
    finished: frame -> that frame's stats.json entry, for the frames it lists
    whose EXR and PNG both exist; frame_files: every frame file there."""

    folder: Path
    stats: dict | None
    finished: dict
    frame_files: list


def earlier_bake(out, mode: str) -> EarlierBake:
    """What ``out/<mode>/`` holds of an earlier bake.

    Raises:
        BakeError: the folder holds frame files but no ffmip stats.json
            (files ffmip did not write, which no bake overwrites), or a
            stats.json that is not ffmip's.
    """
    folder = Path(out) / mode
    files = sorted(p for p in folder.iterdir() if frame_of_file(p.name) is not None) if folder.is_dir() else []
    stats_path = folder / STATS_NAME
    if not stats_path.exists():
        if files:
            raise BakeError(f"{str(folder)!r} holds {files[0].name}" + (f" and {len(files) - 1} more frame files"
                            if len(files) > 1 else "") + " that ffmip did not write (there is no ffmip stats.json "
                            "beside them); ffmip does not overwrite them: choose another output folder")
        return EarlierBake(folder, None, {}, [])
    try:
        doc = json.loads(stats_path.read_text())
    except (OSError, ValueError):
        doc = None
    if not (isinstance(doc, dict) and "ffmip" in doc and isinstance(doc.get("frames"), list)):
        raise BakeError(f"{str(stats_path)!r} is not an ffmip bake's stats.json; ffmip does not overwrite it: "
                        "choose another output folder")
    finished = {}
    for entry in doc["frames"]:
        frame = entry.get("frame") if isinstance(entry, dict) else None
        if isinstance(frame, int) and all((folder / frame_name(frame)).with_suffix(s).is_file()
                                          for s in FRAME_SUFFIXES):
            finished[frame] = entry
    return EarlierBake(folder, doc, finished, files)


def header_differences(stats: dict, header: dict) -> list[str]:
    """How an earlier bake's stats.json differs from ``header`` (what this
    bake's stats.json would hold besides its frames; keys it lacks are not
    compared): one "name: then -> now" per difference, option by option.
    ``threads`` is left out: results do not depend on it."""
    diffs = []
    for key, now in header.items():
        then = stats.get(key)
        if key == "options" and isinstance(then, dict):
            for name, value in now.items():
                if name != "threads" and then.get(name) != value:
                    diffs.append(f"{name}: {then.get(name)!r} -> {value!r}")
        elif then != now:
            diffs.append(f"{key}: {then!r} -> {now!r}")
    return diffs


def clean_output(out) -> list[Path]:
    """Removes what bakes wrote in ``out``: in each folder ``out/<mode>/``
    (a mode of ``ffmip.MODES``) holding ffmip's stats.json, its frame files,
    stats.json and temporaries of them; nothing else (other files and the
    folders stay). Returns the files removed."""
    removed = []
    for mode in api.MODES:
        folder = Path(out) / mode
        if not (folder / STATS_NAME).is_file():
            continue
        earlier_bake(out, mode)  # refuses a stats.json that is not ffmip's
        for p in sorted(folder.iterdir()):
            if p.is_file() and _is_ours(p.name):
                p.unlink()
                removed.append(p)
    return removed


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
    path = Path(out_dir) / mode / STATS_NAME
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
