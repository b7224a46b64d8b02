"""The public filtering API: :class:`MipMap`, :func:`filter` and its result.

Conventions: UV has u to the right and v up, (0, 0) at the texture's
bottom-left corner and (1, 1) at its top-right. Texture arrays are
``[row, col, channel]`` float32 in scene-linear colour with row 0 at v = 0;
texel (row j, col i) covers u in [i/W, (i+1)/W] and v in [j/H, (j+1)/H]. A
footprint is four UV corners in order around the pixel, either orientation.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from . import _native

MODES = (
    "nearest",
    "bilinear",
    "trilinear",
    "footprint_assembly",
    "ffm",
    "ffm_adaptive",
    "ffm_exact",
    "ewa",
    "reference",
    "supersample",
)
WRAPS = ("repeat", "clamp", "black")
SNAPPINGS = ("midpoint", "integer")
TABLE_M = (8, 16, 32, 64)


def _choice(name: str, value, allowed) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, one of {', '.join(allowed)}; got {type(value).__name__}")
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(allowed)}; got {value!r}")
    return value


def _wrap(name: str, value) -> "_native.Wrap":
    return getattr(_native.Wrap, _choice(name, value, WRAPS))


#: Largest texel magnitude a MipMap accepts. The filters blend and weigh
#: differences of texels in float32; beyond about 1.7e38 a difference
#: overflows, and a zero weight times it is NaN. At 1e30 the largest sums
#: (64 texels, byte weights up to 510) stay far inside float32's range.
TEXEL_LIMIT = 1e30


class MipMap:
    """A texture and its MIPmap pyramid, built once and filtered many times.

    Args:
        texels: float32 (or float64) array, shape (H, W, C) with C = 1..4, or
            (H, W) for one channel; scene-linear, row 0 at v = 0. Every value
            must be finite and within ±TEXEL_LIMIT (1e30).
        wrap: "repeat", "clamp" or "black" (zero outside) for both axes.
        wrap_u, wrap_v: per-axis wrap, overriding ``wrap``.

    Odd sizes reduce to ceil(n/2) texels per axis with exact area weights,
    down to 1x1 (see ``addon/native/mipmap.h``).

    Memory: every texel is held as four float32 lanes (16 bytes) whatever C,
    so that each filter reads a texel in one vector load; a one-channel
    texture takes four times its own float32 size. Levels 1 and up add about
    a third more once a mode that reads them first runs.
    """

    def __init__(self, texels, wrap: str = "repeat", *, wrap_u: str | None = None, wrap_v: str | None = None):
        arr = np.asarray(texels)
        if arr.dtype not in (np.float32, np.float64):
            raise TypeError(f"texels must be float32 (scene-linear), got dtype {arr.dtype}; decode images to floats first")
        if arr.ndim == 2:
            arr = arr[:, :, None]
        if arr.ndim != 3:
            raise ValueError(f"texels must have shape (H, W, C) or (H, W), got {arr.shape}")
        if not 1 <= arr.shape[2] <= 4:
            raise ValueError(f"texels must have 1 to 4 channels, got {arr.shape[2]}")
        if arr.shape[0] < 1 or arr.shape[1] < 1:
            raise ValueError(f"texels must be at least 1x1, got {arr.shape[:2]}")
        if arr.shape[0] > 1 << 16 or arr.shape[1] > 1 << 16:
            raise ValueError(f"texels must be at most 65536 on a side, got {arr.shape[:2]}")
        with np.errstate(over="ignore"):  # float64 beyond float32's range becomes Inf, refused below
            arr = np.ascontiguousarray(arr, dtype=np.float32)
        # min and max propagate NaN, and need no temporary array.
        lo, hi = (float(arr.min()), float(arr.max()))
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ValueError("texels must all be finite (found NaN or Inf)")
        if max(-lo, hi) > np.float32(TEXEL_LIMIT):  # the limit as float32 holds it
            raise ValueError(f"texels must lie within ±{TEXEL_LIMIT:g}, found values from {lo:g} to {hi:g}")
        _choice("wrap", wrap, WRAPS)
        self.wrap_u = _choice("wrap_u", wrap_u or wrap, WRAPS)
        self.wrap_v = _choice("wrap_v", wrap_v or wrap, WRAPS)
        self._native = _native.MipMap(arr, _wrap("wrap_u", self.wrap_u), _wrap("wrap_v", self.wrap_v))
        self.shape = arr.shape

    @property
    def channels(self) -> int:
        return self._native.channels

    @property
    def levels(self) -> int:
        """Number of levels, level 0 (the texture) to the 1x1 top."""
        return self._native.levels

    @property
    def pyramid_built(self) -> bool:
        """Whether levels 1 and up have been computed: they are, once, the
        first time a mode that reads them (or :meth:`level`) needs them."""
        return self._native.pyramid_built

    def level(self, l: int) -> np.ndarray:
        """A copy of level ``l`` as float32 (h, w, C), row 0 at v = 0."""
        return self._native.level(l)

    def level_shape(self, l: int) -> tuple[int, int]:
        """(height, width) of level ``l`` in texels."""
        return tuple(self._native.level_shape(l))

    def __repr__(self) -> str:
        h, w, c = self.shape
        return f"MipMap({h}x{w}x{c}, levels={self.levels}, wrap_u={self.wrap_u!r}, wrap_v={self.wrap_v!r})"


@dataclass
class FilterResult:
    """What :func:`filter` returns; leading dimensions follow ``quads``.

    Attributes:
        colors: float32 (..., C) filtered colours, scene-linear.
        level: float32 (...) MIP level used, fractional where two are blended.
        texels: int32 (...) texels fetched for the pixel. FFM modes count the
            whole window (M, or 2 M with two windows), as the paper's hardware
            fetches it; a footprint filtered along its midline
            (FFM_COLLAPSED under collapsed="midline", FFM_MIDLINE) the texels
            read along it, a collapsed one under collapsed="box" the texels
            of its box, and one whose corners all lie in one texel 1;
            ffm_exact and ewa count the texels they weight; reference counts
            the row-sum entries it reads (about the perimeter in texels).
        path: uint8 (...) which path filtered the pixel, a :class:`ffmip.Path`
            code (e.g. TRILINEAR or FFM_TWO_WINDOWS inside ffm_adaptive;
            INVALID for non-finite corners, whose colour is 0).
    """

    colors: np.ndarray
    level: np.ndarray
    texels: np.ndarray
    path: np.ndarray


def _quads(quads) -> tuple[np.ndarray, tuple]:
    arr = np.asarray(quads)
    if arr.dtype not in (np.float32, np.float64):
        raise TypeError(f"quads must be float32 or float64 UV corners, got dtype {arr.dtype}")
    if arr.ndim < 2 or arr.shape[-2:] != (4, 2):
        raise ValueError(f"quads must have shape (N, 4, 2) (or (..., 4, 2)), got {arr.shape}")
    lead = arr.shape[:-2]
    return np.ascontiguousarray(arr.reshape(-1, 4, 2), dtype=np.float64), lead


def _threads(threads) -> int:
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
        raise TypeError(f"threads must be an int, got {type(threads).__name__}")
    if threads < 0:
        raise ValueError(f"threads must be >= 0 (0 = all cores), got {threads}")
    return min(int(threads), os.cpu_count() or 1) if threads else 0


def _M(M) -> int:
    if isinstance(M, bool) or not isinstance(M, (int, np.integer)):
        raise TypeError(f"M must be an int, one of {TABLE_M}; got {type(M).__name__}")
    if M not in TABLE_M:
        raise ValueError(f"M must be one of {TABLE_M}, got {M}")
    return int(M)


def _number(name: str, value, low: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    if not (np.isfinite(value) and value >= low):
        raise ValueError(f"{name} must be finite and >= {low}, got {value}")
    return value


def filter(
    mip: MipMap,
    quads,
    mode: str = "ffm",
    M: int = 16,
    snapping: str = "midpoint",
    threads: int = 0,
    *,
    weights: str = "byte",
    isotropy_limit: float = 2.0,
    two_windows: bool = True,
    collapsed: str = "midline",
    midline_width: float = 0.0,
    exact_window: str = "eq11",
    ewa_max_anisotropy: float = 16.0,
    fa_max_probes: int = 16,
    supersample: int = 8,
) -> FilterResult:
    """Filters ``mip`` over a batch of pixel footprints.

    Args:
        mip: the texture.
        quads: (N, 4, 2) UV corners (or any (..., 4, 2)), float32 or float64;
            float64 keeps precision for repeat wrap far from the origin.
        mode: one of :data:`MODES`.
        M: FFM texels per window: 8, 16, 32 or 64 (ffm, ffm_adaptive, ffm_exact).
        snapping: FFM corner snapping, "midpoint" (MS: the mid-point of the
            texel a corner lies in) or "integer" (I: the nearest texel-grid
            corner; more accurate, as the paper says, at 2-8x MS's table size).
        threads: worker threads at most, 0 = all cores; a small batch takes
            fewer (each gets at least about 0.1 ms of work, a quarter of that
            while a worker polls between calls: ffmip.worker_spin()). Results
            are bit-identical for any count.
        weights: FFM table weights, "byte" (the paper's 0..255) or "float".
        isotropy_limit: ffm_adaptive sends a footprint to trilinear when
            trilinear's square (q^2, q the longer derivative in texels) is at
            most this many times the footprint's area.
        two_windows: ffm_adaptive may split a distorted footprint into two
            windows (2 M texels) when that reaches a finer level.
        collapsed: what ffm and ffm_adaptive do where snapping leaves a
            footprint no area (its snapped corners on one line or point, so the
            tables hold no weights; Path.FFM_COLLAPSED): "midline" takes the
            unsnapped quad at FFM's level as a thin trapezoid, the mean along
            its midline (the longer bimedian) weighted by its width there,
            linear between its ends; "box" a box over the texels the snapped
            corners span.
        midline_width: ffm and ffm_adaptive filter a footprint narrower than
            this many texels at FFM's level (the mean of its ends' widths
            across its midline) along its midline as well, tables or not
            (Path.FFM_MIDLINE); 0 (default) leaves that to collapsed
            footprints, and FFM as the paper describes it otherwise. 1 gives
            far less error than the tables on anisotropic footprints for about
            the same cost (benchmarks/filter_modes.py).
        exact_window: ffm_exact's level: "eq11" (eq 11's level, window grown to
            the quad's cells, up to (a+1)(b+1) texels) or "fit" (FFM's own).
        ewa_max_anisotropy: EWA's cap on major/minor axis ratio (>= 1).
        fa_max_probes: footprint assembly's most probes per pixel (>= 1).
        supersample: n for the n x n samples of mode "supersample" (>= 1).

    Returns:
        :class:`FilterResult`.

    Raises:
        TypeError / ValueError naming the argument that is wrong.
    """
    if not isinstance(mip, MipMap):
        raise TypeError(f"mip must be an ffmip.MipMap, got {type(mip).__name__}")
    q, lead = _quads(quads)
    opt = _native.FilterOptions()
    opt.mode = getattr(_native.Mode, _choice("mode", mode, MODES))
    opt.M = _M(M)
    opt.snapping = getattr(_native.Snapping, _choice("snapping", snapping, SNAPPINGS))
    opt.threads = _threads(threads)
    opt.byte_weights = _choice("weights", weights, ("byte", "float")) == "byte"
    opt.isotropy_limit = float(_number("isotropy_limit", isotropy_limit, 1.0))
    if not isinstance(two_windows, (bool, np.bool_)):
        raise TypeError(f"two_windows must be a bool, got {type(two_windows).__name__}")
    opt.two_windows = bool(two_windows)
    opt.collapsed = getattr(_native.Collapsed, _choice("collapsed", collapsed, ("midline", "box")))
    opt.midline_width = float(_number("midline_width", midline_width, 0.0))
    opt.exact_window = getattr(_native.ExactWindow, _choice("exact_window", exact_window, ("eq11", "fit")))
    opt.ewa_max_anisotropy = float(_number("ewa_max_anisotropy", ewa_max_anisotropy, 1.0))
    for name, value, top in (("fa_max_probes", fa_max_probes, 1024), ("supersample", supersample, 256)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise TypeError(f"{name} must be an int, got {type(value).__name__}")
        if not 1 <= value <= top:
            raise ValueError(f"{name} must be in 1..{top}, got {value}")
    opt.fa_max_probes = int(fa_max_probes)
    opt.supersample = int(supersample)
    colors, level, texels, path = _native.filter(mip._native, q, opt)
    return FilterResult(
        colors=colors.reshape(lead + (mip.channels,)),
        level=level.reshape(lead),
        texels=texels.reshape(lead),
        path=path.reshape(lead),
    )


def paper_premise(mip: MipMap, quads, M: int = 16, snapping: str = "midpoint", threads: int = 0) -> np.ndarray:
    """Whether the paper's border-premise table (Table 1's W) holds the two
    triangles FFM looks up for each footprint.

    Returns uint8 (...): 0 held, 1 missed (a triangle with fewer than two
    corners on the window's border), 2 no lookup (invalid corners, or the
    window fits at no level).
    """
    if not isinstance(mip, MipMap):
        raise TypeError(f"mip must be an ffmip.MipMap, got {type(mip).__name__}")
    q, lead = _quads(quads)
    snap = getattr(_native.Snapping, _choice("snapping", snapping, SNAPPINGS))
    return _native.paper_premise(mip._native, q, _M(M), snap, _threads(threads)).reshape(lead)
