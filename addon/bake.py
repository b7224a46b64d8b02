"""Baking a camera view with every filter mode, and writing what it gives,
with no Blender: the half of the bake that ``ffmip.blender.bake`` hands its
footprints to, usable on any (quads, mask) such as ``synthetic.plane_view``.

Per mode and frame it writes, under ``out/<mode>/``:

- ``frame_NNNN.exr``: float32 RGBA, ZIP-compressed scanline OpenEXR,
  scene-linear colour, alpha = the footprint mask (written by the small
  writer here, so no image library is needed and the bytes depend only on the
  pixels and zlib);
- ``frame_NNNN.png``: 8-bit sRGB preview of the same, alpha = mask;
- ``stats.json``: the options it ran with (:func:`stats_header`: every
  ``ffmip.FilterOptions`` field, the wrap and UV map, so
  :func:`options_from_stats` re-runs it) and per frame the wall time, texels per pixel, the MIP level
  histogram (pixels per whole level, finest first) and the path distribution (for ffm_adaptive: the paper's table,
  pixels by trilinear, by FFM with M texels, by two windows up to 2 M).

Every file is written to a temporary name in its folder and renamed into
place, so an interrupted bake leaves no half file. The same arguments give
the same bytes, except the ``timing`` entries of stats.json (set
``timing=False`` to write them as null and get identical bytes throughout).
"""

from __future__ import annotations

import json
import os
import struct
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

from . import api
from ._native import FilterPath
from ._version import __version__
from .errors import BakeError, Error
from .options import FilterOptions

_UMASK = os.umask(0o022)
os.umask(_UMASK)

PATH_NAMES = {int(v): name for name, v in FilterPath.__members__.items()}


# ---- Colour ------------------------------------------------------------------------


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """The sRGB transfer function, decoded (IEC 61966-2-1)."""
    x = np.asarray(x, np.float32)
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    x = np.clip(np.asarray(x, np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


# ---- Files -------------------------------------------------------------------------


def atomic_write(path, data: bytes) -> None:
    """Writes ``data`` to a temporary file beside ``path``, then renames it
    onto ``path``: readers see the old file or the whole new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual file mode
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _rgba(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 4:
        raise ValueError(f"image must be (H, W, 4) RGBA, got {img.shape}")
    return img


def exr_bytes(image: np.ndarray) -> bytes:
    """A float32 RGBA OpenEXR file (scanline, ZIP compression, 16 rows a
    block) of ``image`` (H, W, 4), row 0 at the bottom (it is written top
    row first, as EXR stores it)."""
    img = _rgba(image).astype("<f4")
    h, w = img.shape[:2]

    def attr(name: str, kind: str, value: bytes) -> bytes:
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value

    chans = b"".join(c.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) for c in "ABGR") + b"\0"
    box = struct.pack("<iiii", 0, 0, w - 1, h - 1)
    header = (
        struct.pack("<ii", 20000630, 2)
        + attr("channels", "chlist", chans)
        + attr("compression", "compression", b"\x03")  # ZIP_COMPRESSION
        + attr("dataWindow", "box2i", box)
        + attr("displayWindow", "box2i", box)
        + attr("lineOrder", "lineOrder", b"\x00")
        + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
        + attr("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
        + attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
        + b"\0"
    )
    top_first = img[::-1]
    planar = top_first[:, :, [3, 2, 1, 0]].transpose(0, 2, 1)  # per row: A..., B..., G..., R...
    blocks = []
    for y in range(0, h, 16):
        raw = np.ascontiguousarray(planar[y : y + 16]).tobytes()
        b = np.frombuffer(raw, np.uint8)
        t = np.concatenate([b[0::2], b[1::2]]).astype(np.int16)
        t[1:] = (t[1:] - t[:-1] + 384) & 0xFF  # OpenEXR's predictor
        packed = zlib.compress(t.astype(np.uint8).tobytes(), 6)
        data = packed if len(packed) < len(raw) else raw
        blocks.append(struct.pack("<ii", y, len(data)) + data)
    offsets, pos = [], len(header) + 8 * len(blocks)
    for blk in blocks:
        offsets.append(pos)
        pos += len(blk)
    return header + struct.pack(f"<{len(offsets)}Q", *offsets) + b"".join(blocks)


def png_bytes(image: np.ndarray) -> bytes:
    """An 8-bit RGBA PNG preview of scene-linear ``image`` (H, W, 4), row 0
    at the bottom: colour through the sRGB transfer function, alpha as is."""
    img = _rgba(image)
    h, w = img.shape[:2]
    out = np.empty((h, w, 4), np.uint8)
    out[..., :3] = np.round(linear_to_srgb(img[..., :3]) * 255)
    out[..., 3] = np.round(np.clip(img[..., 3], 0, 1) * 255)
    rows = np.concatenate([np.zeros((h, 1), np.uint8), out[::-1].reshape(h, w * 4)], 1)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
        + chunk(b"IEND", b"")
    )


def read_texture(path, colorspace: str = "auto") -> np.ndarray:
    """A texture file read with OpenImageIO as float32 (H, W, 4)
    scene-linear, row 0 at the bottom (v = 0).

    colorspace: "auto" (8/16-bit integer files are sRGB, float files are
    linear, unless the file says otherwise), "srgb" or "linear"."""
    try:
        import OpenImageIO as oiio
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise BakeError("reading texture files needs OpenImageIO (pip install openimageio)") from e
    if colorspace not in ("auto", "srgb", "linear"):
        raise BakeError(f"colorspace must be auto, srgb or linear, got {colorspace!r}")
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise BakeError(f"cannot read texture {str(path)!r}: {oiio.geterror()}")
    try:
        spec = inp.spec()
        pixels = inp.read_image(0, 0, 0, spec.nchannels, "float")
    finally:
        inp.close()
    if pixels is None:
        raise BakeError(f"cannot read texture {str(path)!r}")
    pixels = np.asarray(pixels, np.float32).reshape(spec.height, spec.width, spec.nchannels)
    if colorspace == "auto":
        named = spec.get_string_attribute("oiio:ColorSpace", "").lower()
        is_float = spec.format.basetype in (oiio.FLOAT, oiio.HALF, oiio.DOUBLE)
        srgb = "srgb" in named or (not is_float and not any(k in named for k in ("linear", "raw", "scene")))
    else:
        srgb = colorspace == "srgb"
    out = np.ones((spec.height, spec.width, 4), np.float32)
    c = min(spec.nchannels, 4)
    if c <= 2:  # grey (and alpha)
        out[..., :3] = pixels[..., :1]
        if c == 2:
            out[..., 3] = pixels[..., 1]
    else:
        out[..., :c] = pixels[..., :c]
    if srgb:
        out[..., :3] = srgb_to_linear(out[..., :3])
    return np.ascontiguousarray(out[::-1])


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


def rmse(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    """Root mean square difference of the colour channels over the mask."""
    m = np.asarray(mask, bool)
    if not m.any():
        return 0.0
    d = a[m, :3].astype(np.float64) - b[m, :3]
    return float(np.sqrt(np.mean(d * d)))


class Progress:
    """A one-line text progress bar on stderr (plain lines when not a
    terminal)."""

    def __init__(self, total: int, enabled: bool = True, stream=None):
        self.total, self.done, self.enabled = max(total, 1), 0, enabled
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def step(self, label: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        filled = round(30 * self.done / self.total)
        line = f"[{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} {label}"
        if self.tty:
            self.stream.write("\r" + line.ljust(79) + ("\n" if self.done >= self.total else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def frame_name(frame: int) -> str:
    return f"frame_{frame:04d}"


def write_frame(out_dir, mode: str, frame: int, rgba: np.ndarray) -> list[Path]:
    """Writes ``out/<mode>/frame_NNNN.exr`` and ``.png``; returns the paths."""
    base = Path(out_dir) / mode / frame_name(frame)
    exr, png = base.with_suffix(".exr"), base.with_suffix(".png")
    atomic_write(exr, exr_bytes(rgba))
    atomic_write(png, png_bytes(rgba))
    return [exr, png]


def write_stats(out_dir, mode: str, header: dict, frames: list[dict]) -> Path:
    """Writes ``out/<mode>/stats.json``: ``header`` (mode, options, texture)
    and the per-frame statistics."""
    path = Path(out_dir) / mode / "stats.json"
    doc = dict(header, mode=mode, frames=frames)
    atomic_write(path, (json.dumps(doc, indent=2, sort_keys=True) + "\n").encode())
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
