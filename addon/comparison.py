"""Comparing bakes of several modes: the panel layout, the A/B split and the
difference heat map, in numpy.

The compositor tree that ``ffmip.blender.compositor`` builds computes the
same images inside Blender; its constants (the heat palette, the luminance
weights, the grid) come from here, so the tests can check the rendered
panels against these functions on the same bakes.

Images are float32 (H, W, 4) RGBA, scene-linear, row 0 at the bottom, as the
bake writes them (``OUT/<mode>/frame_NNNN.exr``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The heat palette runs black -> red -> yellow -> white: channel c (0 red,
#: 1 green, 2 blue) of a heat t in [0, 1] is clamp(3 t - c, 0, 1). Written
#: as arithmetic, not a colour ramp, because Blender 5's compositor evaluates
#: ramps through a sampled table, which bends them near each stop.
HEAT_CHANNELS = 3

#: Luminance weights of Blender's RGB to BW node under its default OCIO
#: configuration (scene-linear Rec.709 primaries).
LUMINANCE = (0.2126, 0.7152, 0.0722)

#: The default heat scale: a luminance difference of 1/10 saturates to white.
DEFAULT_HEAT_SCALE = 10.0


def heat_map(image: np.ndarray, reference: np.ndarray, scale: float = DEFAULT_HEAT_SCALE) -> np.ndarray:
    """The heat map of ``|image - reference|``: per pixel the luminance of the
    absolute RGB difference, times ``scale``, clamped to [0, 1] and coloured
    through the heat palette (see :data:`HEAT_CHANNELS`). Returns float32
    (H, W, 4), alpha 1.

    image, reference: (H, W, 3 or 4) float arrays of the same size."""
    a, b = np.asarray(image, np.float64), np.asarray(reference, np.float64)
    if a.shape[:2] != b.shape[:2]:
        raise ValueError(f"heat_map needs images of one size, got {a.shape[:2]} and {b.shape[:2]}")
    lum = np.abs(a[..., :3] - b[..., :3]) @ np.asarray(LUMINANCE)
    t = np.clip(lum * scale, 0.0, 1.0)
    out = np.ones(a.shape[:2] + (4,), np.float32)
    for c in range(3):
        out[..., c] = np.clip(HEAT_CHANNELS * t - c, 0.0, 1.0)
    return out


def split_ab(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a`` on the left half, ``b`` on the right (columns ``x < W/2`` from
    ``a``, the rest from ``b``), as the compositor's Split node at 50 % shows
    them. (H, W, 4) each; returns float32 (H, W, 4)."""
    a, b = np.asarray(a, np.float32), np.asarray(b, np.float32)
    if a.shape != b.shape:
        raise ValueError(f"split_ab needs images of one shape, got {a.shape} and {b.shape}")
    out = b.copy()
    half = a.shape[1] // 2
    out[:, :half] = a[:, :half]
    return out


@dataclass(frozen=True)
class SheetLayout:
    """Where each panel sits on the comparison sheet: one column per mode,
    the modes' images in the top row and their heat maps against the
    reference in the bottom row (blank under the reference itself).

    width, height: one panel's size in pixels; columns: modes on the sheet."""

    width: int
    height: int
    columns: int

    @property
    def size(self) -> tuple[int, int]:
        """The sheet's (width, height) in pixels."""
        return self.width * self.columns, 2 * self.height

    def offset(self, column: int, row: int) -> tuple[float, float]:
        """The translation, in pixels, that moves a panel centred on the sheet
        to (column, row), row 0 on top; what the compositor's Translate node
        takes."""
        sheet_w, sheet_h = self.size
        x = (column + 0.5) * self.width - sheet_w / 2
        y = sheet_h / 2 - (row + 0.5) * self.height
        return x, y

    def assemble(self, tops: list[np.ndarray], bottoms: list[np.ndarray | None]) -> np.ndarray:
        """The sheet in numpy, row 0 at the bottom: each top panel composited
        over black (premultiplied alpha over, as the compositor's Alpha Over),
        each bottom panel as it is (None leaves black)."""
        sheet_w, sheet_h = self.size
        sheet = np.zeros((sheet_h, sheet_w, 4), np.float32)
        for col, (top, bottom) in enumerate(zip(tops, bottoms)):
            x0 = col * self.width
            sheet[self.height :, x0 : x0 + self.width] = top  # top row: the upper half of a bottom-up array
            if bottom is not None:
                sheet[: self.height, x0 : x0 + self.width] = bottom
        return sheet
