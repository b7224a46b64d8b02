"""What the figure sections share: the paper's modes, the scene a figure
is drawn on, the display encoding of an image, and how a figure is written
(matplotlib's Agg backend, PNG, small files; the palette and dpi of
:mod:`ffmip.report.speed_error`).

matplotlib and OpenImageIO are imported only inside the functions that use
them, so importing a figure module costs nothing.
"""

from __future__ import annotations

import io as _io
from pathlib import Path

import numpy as np

from ..comparison import LUMINANCE
from .context import ModeSpec, ReportContext, Scene
from .measure import tone_map
from .speed_error import DPI, PALETTE

#: The modes of the paper's figures 7-21, in its order.
PAPER_MODES = (
    ModeSpec.of("trilinear"),
    ModeSpec.of("footprint_assembly"),
    ModeSpec.of("ffm", M=8),
    ModeSpec.of("ffm", M=16),
    ModeSpec.of("ffm", M=32),
)
#: The paper's policy beside them (its Fig. 9 distribution; the flicker target).
ADAPTIVE = ModeSpec.of("ffm_adaptive")

#: Line and bar colours: the palette without its yellow, too faint on white for thin lines.
COLOURS = tuple(c for c in PALETTE if c != "#F0E442")
#: A PNG above this many bytes is written again with a 256-colour palette.
MAX_BYTES = 200_000


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: Path) -> Path:
    """Writes ``fig`` as a PNG at :data:`DPI` and closes it. A file that
    would exceed :data:`MAX_BYTES` (photographic panels) is written with an
    adaptive 256-colour palette instead, which keeps it small. Returns the
    path."""
    from PIL import Image

    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight", pad_inches=0.05)
    pyplot().close(fig)
    data = buf.getvalue()
    if len(data) > MAX_BYTES:
        img = Image.open(_io.BytesIO(data)).convert("RGB").quantize(256, dither=Image.Dither.NONE)
        buf = _io.BytesIO()
        img.save(buf, format="png", optimize=True)
        data = buf.getvalue()
    Path(path).write_bytes(data)
    return Path(path)


def link(ctx: ReportContext, path: Path, alt: str) -> str:
    """The markdown image of figure file ``path``, relative to the report folder."""
    return f"![{alt}]({Path(path).relative_to(ctx.out).as_posix()})"


def scene_of(ctx: ReportContext, builder: str) -> Scene | None:
    """The first of the report's scenes made by BUILDERS[``builder``], or
    one of that name (synthetic stand-ins in tests); None if there is none."""
    return next((s for s in ctx.scenes if s.builder == builder or s.name == builder), None)


def luminance(colors: np.ndarray) -> np.ndarray:
    """Rec.709 luminance (..., ) of scene-linear ``colors`` (..., C >= 3),
    float64; a one-channel input is its own luminance."""
    c = np.asarray(colors, np.float64)
    return c[..., 0] if c.shape[-1] < 3 else c[..., :3] @ np.asarray(LUMINANCE)


def display(image: np.ndarray) -> np.ndarray:
    """A scene-linear (H, W, C >= 3) image (row 0 at the bottom) as float32
    (H, W, 3) display sRGB in [0, 1], for ``imshow(origin="lower")``: the
    report's tone map (:func:`ffmip.report.measure.tone_map`, as FLIP sees it)."""
    return tone_map(np.asarray(image, np.float32)[..., :3])


def mask_of(scene: Scene) -> np.ndarray:
    """bool (H, W): the pixels that have a footprint, row 0 at the bottom."""
    h, w = scene.size
    m = np.zeros(h * w, bool)
    m[scene.pixels] = True
    return m.reshape(h, w)


def fmt(x: float, digits: int = 3) -> str:
    """A number for the page: ``digits`` significant digits, "—" for NaN/None."""
    if x is None or not np.isfinite(x):
        return "—"
    return f"{x:.{digits}g}"
