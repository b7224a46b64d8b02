"""How accuracy is measured, and the targets it is measured against.

One implementation of the error figures that the bake's summary
(``ffmip.blender.cli``), ``benchmarks/filter_modes.py``, the accuracy tests
and ``docs/performance.md`` print, so a figure means the same wherever it
appears:

- :func:`rmse`: root mean square difference of the colour channels, over a
  mask;
- :func:`minified`: which footprints are minified (trilinear's level above
  0), the pixels where the filters differ and errors are compared;
- :func:`ratio`: a measurement over the same measurement of a baseline, from
  the same run;
- :func:`path_distribution`: the share of pixels per filter path, grouped as
  the paper's Fig. 9 counts them (:data:`FIG9`);
- :func:`targets`: the paper's claims and the project's accuracy and speed
  targets, read from ``targets.toml`` beside this module (the one place they
  are written down).

Needs numpy only (no bpy).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._native import FilterPath

TARGETS_FILE = Path(__file__).with_name("targets.toml")

#: What a target can measure, per config, in one benchmark run (units in the text).
MEASURES = {
    # benchmarks/filter_modes.py
    "rmse": "RMSE against reference on the minified pixels (scene-linear colour units)",
    "ns_1": "nanoseconds a pixel on one thread (median of the timed runs)",
    "mpx_per_s": "million pixels a second on one thread (1000 / ns_1)",
    "thread_speedup": "one thread's time over all threads' (ns_1 / ns_all)",
    # benchmarks/filter_modes.py --against REV (targets with a revision)
    "revision_speedup": "the revision's ns_1 over this build's, on the same footprints, timed interleaved",
    "two_thread_speedup": "one thread's time over two threads', on sets of 64k footprints and up",
    # benchmarks/footprints_blender.py
    "footprints_s": "seconds of ffmip.blender.footprints() on its 1920x1080 view (median)",
    "bake_s": "seconds of the 600x600 bake of every mode, start-up excluded (median)",
}


def rmse(colors: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Root mean square difference of the colour channels of two images or
    pixel lists, in their (scene-linear) units.

    colors, reference: (..., C) arrays of the same shape, C = 1..4; the first
        three channels are compared (alpha, the fourth, is not). Computed in
        float64 whatever their dtype.
    mask: optional bool array of shape ``colors.shape[:-1]``: only its True
        pixels count. A mask (or input) with no pixel gives NaN: there is no
        error to report.
    """
    a, b = np.asarray(colors), np.asarray(reference)
    if a.shape != b.shape or a.ndim < 1:
        raise ValueError(f"rmse: colors {a.shape} and reference {b.shape} must be (..., C) of the same shape")
    if mask is not None:
        m = np.asarray(mask)
        if m.dtype != bool or m.shape != a.shape[:-1]:
            raise ValueError(f"rmse: mask must be a bool array of shape {a.shape[:-1]}, got {m.dtype} {m.shape}")
        a, b = a[m], b[m]
    if a.size == 0:
        return math.nan
    d = a[..., :3].astype(np.float64) - b[..., :3]
    return float(np.sqrt(np.mean(d * d)))


def minified(mip, quads: np.ndarray) -> np.ndarray:
    """The minified footprints: bool (...) for quads (..., 4, 2), True where
    trilinear filtering picks a level above 0. Elsewhere (magnified or
    one-to-one) every mode reads about the same texels of level 0 and their
    errors say little about filtering, so accuracy is compared on these.

    mip: an ``ffmip.MipMap``; quads: UV corners as ``ffmip.filter`` takes them.
    """
    from . import api

    return api.filter(mip, quads, "trilinear").level > 0


def ratio(value: float, baseline: float) -> float:
    """value / baseline, both measured in the same run; NaN where the
    baseline is 0 (e.g. the reference's error against itself)."""
    return value / baseline if baseline != 0 else math.nan


#: The paper's Fig. 9 distribution (section 3): pixel counts.
FIG9 = {"pixels": 275_334, "trilinear": 246_678, "ffm": 28_656, "two_windows": 8_836}


def path_distribution(paths: np.ndarray, weights: np.ndarray | None = None) -> dict:
    """The share of pixels per path group, from FilterResult.path (N,) uint8;
    with ``weights`` (N,) (e.g. each pixel's squared error), the share of
    their sum instead.

    Returns a dict of fractions (0..1): "trilinear" (bilinear and trilinear),
    "ffm" (one window), "two_windows", "ffm_total" (everything that is not
    trilinear, as the paper counts FFM), and "other", a dict of the remaining
    paths by ffmip.FilterPath name (collapsed, midline, level fallback, ...).
    """
    trilinear = {int(FilterPath.BILINEAR), int(FilterPath.TRILINEAR)}
    one, two = int(FilterPath.FFM), int(FilterPath.FFM_TWO_WINDOWS)
    counts = np.bincount(np.asarray(paths).astype(np.int64), weights=weights, minlength=256).astype(np.float64)
    n = float(counts.sum()) or 1.0
    tri = sum(float(counts[c]) for c in trilinear)
    other = {FilterPath(c).name: float(counts[c]) / n for c in np.flatnonzero(counts)
             if c not in trilinear and c not in (one, two)}
    return {"trilinear": tri / n, "ffm": float(counts[one]) / n, "two_windows": float(counts[two]) / n,
            "ffm_total": 1 - tri / n, "other": other}


def fig9_distribution() -> dict:
    """Fig. 9's fractions in :func:`path_distribution`'s keys ("ffm" is FFM
    less its two-window pixels)."""
    n = FIG9["pixels"]
    return {"trilinear": FIG9["trilinear"] / n, "ffm": (FIG9["ffm"] - FIG9["two_windows"]) / n,
            "two_windows": FIG9["two_windows"] / n, "ffm_total": FIG9["ffm"] / n, "other": {}}


@dataclass(frozen=True)
class Target:
    """One claim or target from ``targets.toml``.

    The value it bounds is ``measure`` of ``config`` (a mode and its
    ``ffmip.filter`` options; None for a measure of a whole benchmark),
    divided by the same measure of ``against`` when that is given (a ratio
    from one run). It holds when the value is below ``below``, at most
    ``at_most`` and at least ``at_least`` (each bound that is set).
    ``benchmark`` names the script under ``benchmarks/`` that measures it;
    with a ``revision``, it is measured by that script's ``--against
    revision`` run, which times this build beside the revision's. ``sets``
    names the footprint sets it is evaluated on (None: every set)."""

    id: str
    source: str  # "paper" (the paper's claim), "notes" (paper/NOTES.md) or "project"
    text: str
    measure: str  # a key of MEASURES
    config: dict | None = None  # {"mode": ..., filter options...}
    against: dict | None = None
    benchmark: str = "filter_modes"
    below: float | None = None
    at_most: float | None = None
    at_least: float | None = None
    tested: bool = False  # asserted by tests/unit/test_accuracy.py on its grazing plane
    min_cpus: int = 1  # not evaluated on machines with fewer hardware threads
    revision: str | None = None  # a commit: measured by `benchmark --against revision`
    sets: tuple[str, ...] | None = None

    def __post_init__(self):
        if self.sets is not None:
            object.__setattr__(self, "sets", tuple(self.sets))
        if self.measure not in MEASURES:
            raise ValueError(f"target {self.id!r}: measure must be one of {', '.join(MEASURES)}, got {self.measure!r}")
        if self.below is None and self.at_most is None and self.at_least is None:
            raise ValueError(f"target {self.id!r} sets no bound (below, at_most or at_least)")
        for spec in (self.config, self.against):
            if spec is not None and "mode" not in spec:
                raise ValueError(f"target {self.id!r}: config and against need a mode, got {spec!r}")

    def value(self, measure_of) -> float:
        """The bounded value; ``measure_of(config, measure)`` returns one
        measurement of a config ({"mode": ..., options...} or None)."""
        v = measure_of(self.config, self.measure)
        return ratio(v, measure_of(self.against, self.measure)) if self.against is not None else v

    def holds(self, value: float) -> bool:
        """Whether ``value`` meets every bound (NaN meets none)."""
        if math.isnan(value):
            return False
        return ((self.below is None or value < self.below)
                and (self.at_most is None or value <= self.at_most)
                and (self.at_least is None or value >= self.at_least))

    def bound(self) -> str:
        """The bounds as text, e.g. "<= 0.75" or ">= 0.95, <= 1.05"."""
        parts = [f"{op} {v:g}" for op, v in ((">=", self.at_least), ("<", self.below), ("<=", self.at_most))
                 if v is not None]
        return ", ".join(parts)


def targets(path: str | Path | None = None) -> list[Target]:
    """The targets of ``targets.toml`` (or of ``path``), in file order."""
    with open(path or TARGETS_FILE, "rb") as f:
        doc = tomllib.load(f)
    out = [Target(**entry) for entry in doc.get("target", [])]
    ids = [t.id for t in out]
    if len(set(ids)) != len(ids):
        raise ValueError(f"duplicate target ids in {path or TARGETS_FILE}")
    return out
