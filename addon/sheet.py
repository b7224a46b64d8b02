"""Contact sheets of a bake: every chosen mode beside the reference, labelled
with its mode, M, milliseconds per frame and error against the reference,
with zoomed crops of the regions where the modes differ most; for a frame
range, one sheet per frame and an animated GIF of them.

Built from a bake's files (``OUT/<mode>/frame_NNNN.exr`` and
``stats.json``), with no Blender: the sheet is assembled in scene-linear
colour and written by ``ffmip.io`` (sRGB through OCIO); OpenImageIO draws
the labels with its bundled DroidSans font. The
paper's figures 7-15 are the model: the same view in every mode, crops that
show the texels.

Writes ``OUT/frame_NNNN.png`` per frame, ``OUT/sheet.gif`` for two frames or
more (where the installed OpenImageIO can write GIFs: its 3.0 wheels cannot;
``sheet.json`` then says so), and ``OUT/sheet.json`` with every number a
label shows.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from . import io, metrics
from .bake import frame_name
from .errors import BakeError

LABEL_HEIGHT = 36  # pixels of the label band above each panel
GAP = 4            # pixels between panels
#: Scene-linear grey for pixels no footprint covered (about 0.25 in sRGB), so
#: the mask's edge shows against black gaps.
UNCOVERED = 0.05


@dataclass(frozen=True)
class Crop:
    """A square region of the view, in pixels of the bake (row 0 at the
    bottom): rows [y, y + size), columns [x, x + size)."""

    x: int
    y: int
    size: int


def read_frame(bake_dir: Path, mode: str, frame: int) -> np.ndarray:
    """A baked frame as float32 (H, W, 4), scene-linear, row 0 at the bottom."""
    path = Path(bake_dir) / mode / f"{frame_name(frame)}.exr"
    if not path.is_file():
        raise BakeError(f"no bake of mode {mode!r} for frame {frame}: {path} is missing")
    return io.read_texture(path)


def read_stats(bake_dir: Path, mode: str) -> dict:
    path = Path(bake_dir) / mode / "stats.json"
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise BakeError(f"no bake of mode {mode!r} in {bake_dir} ({path} is missing)") from None
    except json.JSONDecodeError as e:
        raise BakeError(f"{path} is not valid JSON: {e}") from None


def difference_crops(images: list[np.ndarray], reference: np.ndarray, mask: np.ndarray, *,
                     count: int, size: int) -> list[Crop]:
    """The ``count`` non-overlapping ``size`` x ``size`` windows where the
    images differ most from the reference: by the sum, over the window's
    masked pixels, of the largest absolute colour difference any image has
    there. Windows are chosen greedily, best first; fewer come back where
    the view has no room or no difference left."""
    h, w = mask.shape
    size = min(size, h, w)
    diff = np.zeros((h, w))
    for img in images:
        diff = np.maximum(diff, np.abs(img[..., :3].astype(np.float64) - reference[..., :3]).max(-1))
    diff *= mask
    # Window sums from the summed-area table, one per top-left corner.
    sat = np.zeros((h + 1, w + 1))
    sat[1:, 1:] = diff.cumsum(0).cumsum(1)
    sums = sat[size:, size:] - sat[:-size, size:] - sat[size:, :-size] + sat[:-size, :-size]
    crops = []
    for _ in range(count):
        k = int(np.argmax(sums))
        y, x = divmod(k, sums.shape[1])
        if not sums[y, x] > 0:
            break
        crops.append(Crop(x, y, size))
        # No later window may overlap this one.
        sums[max(0, y - size + 1) : y + size, max(0, x - size + 1) : x + size] = -np.inf
    return crops


def _panel(image: np.ndarray) -> np.ndarray:
    """A bake (H, W, 4) as the sheet's scene-linear RGB, uncovered pixels grey."""
    rgb = image[..., :3].astype(np.float32)
    rgb[image[..., 3] <= 0] = UNCOVERED
    return rgb


def _zoom(rgb: np.ndarray, crop: Crop, width: int) -> np.ndarray:
    """The crop enlarged with whole pixels (nearest) to ``width`` or less."""
    region = rgb[crop.y : crop.y + crop.size, crop.x : crop.x + crop.size]
    factor = max(1, width // crop.size)
    return np.repeat(np.repeat(region, factor, 0), factor, 1)


def _label(text_lines: list[str], width: int) -> np.ndarray:
    """A label band (LABEL_HEIGHT x width x 3), white text on black, row 0 at the bottom."""
    buf = oiio.ImageBuf(oiio.ImageSpec(width, LABEL_HEIGHT, 3, "float"))
    for k, line in enumerate(text_lines):
        oiio.ImageBufAlgo.render_text(buf, 4, 15 + 16 * k, line, 13, "DroidSans", (1.0, 1.0, 1.0))
    return np.asarray(buf.get_pixels(oiio.FLOAT), np.float32).reshape(LABEL_HEIGHT, width, 3)[::-1]


def _ms(stats: dict, frame: int) -> float | None:
    for st in stats.get("frames", []):
        if st.get("frame") == frame and st.get("timing"):
            return 1000.0 * st["timing"]["filter_s"]
    return None


def _describe(mode: str, stats: dict, frame: int, error: float | None) -> dict:
    options = stats.get("options", {})
    ffm_like = mode.startswith("ffm")
    return {
        "mode": mode,
        "M": options.get("M") if ffm_like else None,
        "ms": _ms(stats, frame),
        "rmse": error,
    }


def _label_lines(d: dict) -> list[str]:
    head = d["mode"] + (f"  M={d['M']}" if d["M"] is not None else "")
    ms = f"{d['ms']:.1f} ms" if d["ms"] is not None else "time not recorded"
    err = "(the reference)" if d["rmse"] is None else f"RMSE {d['rmse']:.5f}"
    return [head, f"{ms}   {err}"]


def contact_sheet(bake_dir, out, *, modes=None, frames=None, reference: str = "reference", crops: int = 2,
                  crop_size: int = 24, fps: float = 8.0) -> dict:
    """Assembles the contact sheets of a bake.

    Args:
        bake_dir: the bake's output folder.
        out: the folder for the sheets (created).
        modes: modes to show, in order (default: every baked mode but the
            reference); the reference is shown last.
        frames: frame numbers (default: those in the reference's stats.json).
        reference: the mode errors and crops are measured against.
        crops: zoomed crops per panel (0 for none).
        crop_size: a crop's side in bake pixels.
        fps: the GIF's frame rate.

    Returns what sheet.json holds: per frame, per mode, the numbers labelled.
    """
    bake_dir, out = Path(bake_dir), Path(out)
    if modes is None:
        modes = sorted(p.parent.name for p in bake_dir.glob("*/stats.json") if p.parent.name != reference)
    modes = [m for m in dict.fromkeys(modes) if m != reference]
    if not modes:
        raise BakeError(f"no modes to show beside {reference!r} in {bake_dir}")
    if not (isinstance(crops, int) and 0 <= crops <= 8) or not (isinstance(crop_size, int) and 4 <= crop_size <= 256):
        raise BakeError(f"crops must be 0..8 and crop_size 4..256, got {crops} and {crop_size}")
    stats = {m: read_stats(bake_dir, m) for m in modes + [reference]}
    if frames is None:
        frames = [st["frame"] for st in stats[reference]["frames"]]
    frames = [int(f) for f in frames]
    if not frames:
        raise BakeError("no frames to show")

    summary, sheets = {"reference": reference, "frames": []}, []
    for frame in frames:
        ref = read_frame(bake_dir, reference, frame)
        images = {m: read_frame(bake_dir, m, frame) for m in modes}
        for m, img in images.items():
            if img.shape != ref.shape:
                raise BakeError(f"bake {m!r} is {img.shape[1]}x{img.shape[0]}, the reference "
                                f"{ref.shape[1]}x{ref.shape[0]}: bake them together")
        mask = ref[..., 3] > 0
        windows = difference_crops(list(images.values()), ref, mask, count=crops, size=crop_size)
        shown = {**images, reference: ref}
        described = [_describe(m, stats[m], frame, None if m == reference else metrics.rmse(img, ref, mask))
                     for m, img in shown.items()]
        summary["frames"].append({"frame": frame, "crops": [vars(c) for c in windows], "panels": described})
        sheets.append(_sheet(shown, described, windows))

    out.mkdir(parents=True, exist_ok=True)
    rgba = [np.concatenate([s, np.ones(s.shape[:2] + (1,), np.float32)], -1) for s in sheets]
    for frame, sheet in zip(frames, rgba):
        io.write_png(out / f"{frame_name(frame)}.png", sheet)
    summary["animation"] = None
    if len(rgba) > 1:
        try:
            summary["animation"] = io.write_gif(out / "sheet.gif", rgba, fps).name
        except io.ImageFileError as e:  # an OpenImageIO built without a GIF writer (3.0's wheels)
            summary["animation"] = f"not written: {e}"
    io.atomic_write(out / "sheet.json", (json.dumps(summary, indent=2, sort_keys=True) + "\n").encode())
    return summary


def _sheet(shown: dict, described: list[dict], windows: list[Crop]) -> np.ndarray:
    """One frame's sheet, scene-linear RGB, row 0 at the bottom: per mode a
    column of label, image and crops, left to right."""
    h, w = next(iter(shown.values())).shape[:2]
    columns = []
    for (mode, img), d in zip(shown.items(), described):
        rgb = _panel(img)
        parts = [_label(_label_lines(d), w), rgb]
        parts += [_fit(_zoom(rgb, c, w), w) for c in windows]
        # Stack top to bottom in reading order; arrays are bottom-up, so reverse.
        columns.append(np.concatenate([_pad_below(p) for p in parts][::-1], 0))
    height = max(c.shape[0] for c in columns)
    gap = np.zeros((height, GAP, 3), np.float32)
    padded = [np.concatenate([np.zeros((height - c.shape[0], w, 3), np.float32), c], 0) for c in columns]
    return np.concatenate([x for c in padded for x in (c, gap)][:-1], 1)


def _fit(panel: np.ndarray, width: int) -> np.ndarray:
    """``panel`` centred on a black strip ``width`` wide (crops are zoomed
    by whole factors, so they may be narrower than the view)."""
    h, pw = panel.shape[:2]
    strip = np.zeros((h, width, 3), np.float32)
    x0 = (width - pw) // 2
    strip[:, x0 : x0 + pw] = panel[:, :width]
    return strip


def _pad_below(panel: np.ndarray) -> np.ndarray:
    """``panel`` with a GAP-high black strip under it."""
    return np.concatenate([np.zeros((GAP,) + panel.shape[1:], np.float32), panel], 0)


# ---- Command line ------------------------------------------------------------------------


def add_command(subparsers) -> None:
    """Registers ``sheet`` on an argparse subparsers object."""
    p = subparsers.add_parser("sheet", help="contact sheets of a bake: modes side by side, labelled, with crops")
    p.add_argument("bake", help="the bake's output folder (what `bake --out` wrote)")
    p.add_argument("--out", help="folder for the sheets (default: BAKE/sheet)")
    p.add_argument("--modes", help="comma-separated modes (default: every baked mode)")
    p.add_argument("--frames", help="comma-separated frame numbers (default: every baked frame)")
    p.add_argument("--reference", default="reference", help="the mode errors are measured against")
    p.add_argument("--crops", type=int, default=2, help="zoomed crops per panel (default 2)")
    p.add_argument("--crop-size", type=int, default=24, help="a crop's side in bake pixels (default 24)")
    p.add_argument("--fps", type=float, default=8.0, help="the animation's frame rate (default 8)")
    p.set_defaults(func=_run_command)


def _run_command(args) -> int:
    modes = [m.strip() for m in args.modes.split(",") if m.strip()] if args.modes else None
    try:
        frames = [int(f) for f in args.frames.split(",") if f.strip()] if args.frames else None
    except ValueError:
        raise BakeError(f"--frames takes comma-separated frame numbers, got {args.frames!r}") from None
    if not (math.isfinite(args.fps) and args.fps > 0):
        raise BakeError(f"--fps must be positive, got {args.fps}")
    out = Path(args.out) if args.out else Path(args.bake) / "sheet"
    summary = contact_sheet(args.bake, out, modes=modes, frames=frames, reference=args.reference,
                            crops=args.crops, crop_size=args.crop_size, fps=args.fps)
    n = len(summary["frames"])
    print(f"wrote {n} sheet{'s' if n != 1 else ''} to {out}")
    if summary["animation"]:
        print(f"animation: {summary['animation']}")
    return 0
