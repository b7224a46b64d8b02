"""The public filtering API: :class:`MipMap`, :func:`filter` and its result.

Conventions: UV has u to the right and v up, (0, 0) at the texture's
bottom-left corner and (1, 1) at its top-right. Texture arrays are
``[row, col, channel]`` float32 in scene-linear colour with row 0 at v = 0;
texel (row j, col i) covers u in [i/W, (i+1)/W] and v in [j/H, (j+1)/H]. A
footprint is four UV corners in order around the pixel, either orientation.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np

from . import _native
from .cache import choose_default_directory
from .errors import OptionTypeError, OptionValueError
from .options import MODES, SNAPPINGS, TABLE_M, WRAPS, FilterOptions, as_options, check_choice  # noqa: F401 (re-exported)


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
        wrap: one of :data:`WRAPS` ("repeat", "clamp", "black": zero outside)
            for both axes.
        wrap_u, wrap_v: per-axis wrap, overriding ``wrap``.

    Raises:
        OptionTypeError / OptionValueError naming the argument that is wrong.

    Odd sizes reduce to ceil(n/2) texels per axis with exact area weights,
    down to 1x1 (see ``addon/native/mipmap.h``). The texture, its shape and
    its wraps are fixed once built: ``shape``, ``wrap_u`` and ``wrap_v`` are
    read-only.

    Memory: every texel is held as four float32 lanes (16 bytes) whatever C,
    so that each filter reads a texel in one vector load; a one-channel
    texture takes four times its own float32 size. Levels 1 and up add about
    a third more once a mode that reads them first runs.
    """

    def __init__(self, texels, wrap: str = "repeat", *, wrap_u: str | None = None, wrap_v: str | None = None):
        arr = np.asarray(texels)
        if arr.dtype not in (np.float32, np.float64):
            raise OptionTypeError(
                f"texels must be float32 (scene-linear), got dtype {arr.dtype}; decode images to floats first"
            )
        if arr.ndim == 2:
            arr = arr[:, :, None]
        if arr.ndim != 3:
            raise OptionValueError(f"texels must have shape (H, W, C) or (H, W), got {arr.shape}")
        if not 1 <= arr.shape[2] <= 4:
            raise OptionValueError(f"texels must have 1 to 4 channels, got {arr.shape[2]}")
        if arr.shape[0] < 1 or arr.shape[1] < 1:
            raise OptionValueError(f"texels must be at least 1x1, got {arr.shape[:2]}")
        if arr.shape[0] > 1 << 16 or arr.shape[1] > 1 << 16:
            raise OptionValueError(f"texels must be at most 65536 on a side, got {arr.shape[:2]}")
        with np.errstate(over="ignore"):  # float64 beyond float32's range becomes Inf, refused below
            arr = np.ascontiguousarray(arr, dtype=np.float32)
        # min and max propagate NaN, and need no temporary array.
        lo, hi = (float(arr.min()), float(arr.max()))
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise OptionValueError("texels must all be finite (found NaN or Inf)")
        if max(-lo, hi) > np.float32(TEXEL_LIMIT):  # the limit as float32 holds it
            raise OptionValueError(f"texels must lie within ±{TEXEL_LIMIT:g}, found values from {lo:g} to {hi:g}")
        check_choice("wrap", wrap, WRAPS)
        wraps = (check_choice("wrap_u", wrap_u or wrap, WRAPS), check_choice("wrap_v", wrap_v or wrap, WRAPS))
        self._native = _native.MipMap(arr, *(_native.Wrap.__members__[w] for w in wraps))
        self._shape = arr.shape
        self._wraps = wraps

    @property
    def shape(self) -> tuple[int, int, int]:
        """(H, W, C) of the texture (level 0); C = 1 for a 2-D input."""
        return self._shape

    @property
    def wrap_u(self) -> str:
        """The wrap along u (columns), one of :data:`WRAPS`."""
        return self._wraps[0]

    @property
    def wrap_v(self) -> str:
        """The wrap along v (rows), one of :data:`WRAPS`."""
        return self._wraps[1]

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
        path: uint8 (...) which path filtered the pixel, a
            :class:`ffmip.FilterPath` code (e.g. TRILINEAR or FFM_TWO_WINDOWS
            inside ffm_adaptive; INVALID for non-finite corners, whose colour
            is 0).
    """

    colors: np.ndarray
    level: np.ndarray
    texels: np.ndarray
    path: np.ndarray


def _mipmap(mip) -> MipMap:
    if not isinstance(mip, MipMap):
        raise OptionTypeError(f"mip must be an ffmip.MipMap, got {type(mip).__name__}")
    return mip


def _quads(quads) -> tuple[np.ndarray, tuple]:
    arr = np.asarray(quads)
    if arr.dtype not in (np.float32, np.float64):
        raise OptionTypeError(f"quads must be float32 or float64 UV corners, got dtype {arr.dtype}")
    if arr.ndim < 2 or arr.shape[-2:] != (4, 2):
        raise OptionValueError(f"quads must have shape (N, 4, 2) (or (..., 4, 2)), got {arr.shape}")
    lead = arr.shape[:-2]
    return np.ascontiguousarray(arr.reshape(-1, 4, 2), dtype=np.float64), lead


# One conversion per options value, not per call (a small batch's call paid
# more for it than for its pixels); callers read the struct and never change it.
@functools.lru_cache(maxsize=256)
def _native_options(opt: FilterOptions) -> "_native.FilterOptions":
    # More workers than cores only add wake-ups; results do not depend on the count.
    native = opt.to_native()
    native.threads = min(opt.threads, os.cpu_count() or 1)
    return native


def filter(mip: MipMap, quads, options: FilterOptions | str | None = None, /, **fields) -> FilterResult:
    """Filters ``mip`` over a batch of pixel footprints.

    Args:
        mip: the texture.
        quads: (N, 4, 2) UV corners (or any (..., 4, 2)), float32 or float64;
            float64 keeps precision for repeat wrap far from the origin.
        options: a :class:`FilterOptions`, or a mode name (one of
            :data:`MODES`) for the default options in that mode; None: the
            defaults (mode "ffm").
        **fields: any :class:`FilterOptions` field (``mode``, ``M``,
            ``snapping``, ``threads``, ``isotropy_limit``, ...), overriding
            ``options``; see :class:`FilterOptions` for each one's meaning,
            default and range. ``threads`` is at most the core count, and a
            small batch takes fewer workers than it allows (each must get
            enough pixels to pay for waking it, fewer while workers poll
            between calls: ffmip.worker_spin()). Results are bit-identical
            for any count.

    Returns:
        :class:`FilterResult`.

    Raises:
        OptionTypeError / OptionValueError naming the argument or option that
        is wrong. KeyboardInterrupt (or what another signal handler raises)
        soon after Ctrl-C on the main thread, however long the batch
        (docs/memory.md): nothing is returned then, and the next call works.
    """
    _mipmap(mip)
    q, lead = _quads(quads)
    opt = as_options(options, **fields)
    choose_default_directory()
    colors, level, texels, path = _native.filter(mip._native, q, _native_options(opt))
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
    _mipmap(mip)
    q, lead = _quads(quads)
    opt = _native_options(FilterOptions(M=M, snapping=snapping, threads=threads))
    choose_default_directory()
    return _native.paper_premise(mip._native, q, opt.M, opt.snapping, opt.threads).reshape(lead)
