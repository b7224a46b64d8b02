"""The paper's figures 16-18: the MIP level each mode uses along the pixel
order, on the checkerboard scene.

The paper's ray tracer renders the image from the top row to the bottom
row, and its figures plot the level of each pixel against the pixel's
number in that order, for trilinear, footprint assembly and FFM. Its text
(section 3): FFM goes to the finer levels earlier in that order than
trilinear and a little later than footprint assembly, because a distorted
footprint widens FFM's bounding box (its Fig. 6); a larger M narrows the
gap, and at M = 16 and 32 FFM "catches up with footprint assembly".

Here the same sequence (top row first, left to right), each mode's
``ModeResult.level`` (fractional where a mode blends two levels), and three
measures of that statement: each mode's mean level; for each FFM mode the
mean level difference to footprint assembly and to trilinear over the same
pixels; and, per whole level k, the first scanline from the top whose mean
level is below k (where the mode "switches" to level k - 1).
"""

from __future__ import annotations

import numpy as np

from .context import ReportContext, Section
from .plotting import COLOURS, PAPER_MODES, fmt, link, pyplot, save, scene_of

#: At most this many points of a sequence are drawn (every k-th pixel).
MAX_POINTS = 40_000

TRILINEAR, ASSEMBLY, FFM = PAPER_MODES[0], PAPER_MODES[1], PAPER_MODES[2:]


def pixel_order(size: tuple[int, int], pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The paper's rendering order of a scene's pixels: indices (n,) into
    ``pixels`` sorting them top row first, each row left to right, and the
    scanline of each pixel in that order (0 = the top row), int64 (n,).

    size: (height, width); pixels: flat indices row * width + col, row 0 at
    the bottom."""
    h, w = size
    row, col = np.divmod(np.asarray(pixels, np.int64), w)
    scanline = h - 1 - row
    order = np.lexsort((col, scanline))
    return order, scanline[order]


def scanline_means(scanline: np.ndarray, values: np.ndarray, height: int) -> np.ndarray:
    """Mean of ``values`` per scanline (height,), NaN on a scanline without pixels."""
    count = np.bincount(scanline, minlength=height)
    total = np.bincount(scanline, weights=np.asarray(values, np.float64), minlength=height)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def switch_scanlines(means: np.ndarray, levels: range) -> dict[int, int | None]:
    """For each level k, the first scanline (from the top) whose mean level
    is below k, None if none is."""
    out = {}
    for k in levels:
        below = np.flatnonzero(means < k)
        out[k] = int(below[0]) if len(below) else None
    return out


def measure(ctx: ReportContext, scene) -> dict:
    """The section's numbers on ``scene`` (JSON-able), and under "_" keys
    the pixel order and each mode's levels in it (for the figures)."""
    order, scanline = pixel_order(scene.size, scene.pixels)
    height = scene.size[0]
    levels = {s.label: ctx.result(scene, s).level[order].astype(np.float64) for s in PAPER_MODES}
    top = int(np.ceil(max(float(v.max()) for v in levels.values())))
    means = {label: scanline_means(scanline, v, height) for label, v in levels.items()}
    tri, fa = levels[TRILINEAR.label], levels[ASSEMBLY.label]
    return {
        "scene": scene.key,
        "pixels": int(len(order)),
        "mean_level": {label: float(v.mean()) for label, v in levels.items()},
        "above_assembly": {s.label: float((levels[s.label] - fa).mean()) for s in FFM},
        "below_trilinear": {s.label: float((tri - levels[s.label]).mean()) for s in FFM},
        "switch_scanline": {label: switch_scanlines(m, range(1, top + 1)) for label, m in means.items()},
        "scanline_mean": {label: [None if np.isnan(x) else round(float(x), 4) for x in m] for label, m in means.items()},
        "_levels": levels,
        "_order": order,
    }


def _sequence_figure(ctx, scene, d):
    plt = pyplot()
    labels = [s.label for s in PAPER_MODES]
    fig, axes = plt.subplots(len(labels), 1, figsize=(7.5, 1.35 * len(labels) + 0.6), sharex=True, sharey=True)
    n = d["pixels"]
    step = max(1, -(-n // MAX_POINTS))
    x = np.arange(0, n, step)
    for ax, label, colour in zip(axes, labels, COLOURS):
        ax.plot(x, d["_levels"][label][::step], lw=0.4, color=colour)
        ax.set_title(label, fontsize=8, loc="left")
        ax.set_ylabel("MIP level", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("pixel number, top row first (pixels)" + (f"; every {step}th drawn" if step > 1 else ""),
                        fontsize=8)
    fig.suptitle(f"MIP level along the pixel order, {scene.title}", fontsize=9)
    fig.tight_layout()
    return save(fig, ctx.figure(f"levels-sequence-{scene.slug}"))


def _scanline_figure(ctx, scene, d):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    for s, colour in zip(PAPER_MODES, COLOURS):
        m = np.array([np.nan if v is None else v for v in d["scanline_mean"][s.label]])
        ax.plot(np.arange(len(m)), m, lw=1.1, color=colour, label=s.label)
    ax.set_xlabel("scanline from the top (pixels)")
    ax.set_ylabel("mean MIP level on the scanline")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"Mean MIP level per scanline, {scene.title}", fontsize=9)
    fig.tight_layout()
    return save(fig, ctx.figure(f"levels-scanlines-{scene.slug}"))


def _map_figure(ctx, scene, d):
    plt = pyplot()
    h, w = scene.size
    flat = scene.pixels[d["_order"]]
    top = max(float(v.max()) for v in d["_levels"].values())
    fig, axes = plt.subplots(1, len(PAPER_MODES), figsize=(2.1 * len(PAPER_MODES) + 0.8, 2.5))
    for ax, s in zip(axes, PAPER_MODES):
        img = np.full(h * w, np.nan)
        img[flat] = d["_levels"][s.label]
        im = ax.imshow(img.reshape(h, w), origin="lower", cmap="viridis", vmin=0.0, vmax=max(top, 1.0),
                       interpolation="nearest")
        ax.set_title(s.label, fontsize=7)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(im, ax=list(axes), shrink=0.85, label="MIP level")
    return save(fig, ctx.figure(f"levels-maps-{scene.slug}"))


def _statements(d) -> list[str]:
    mean, above, below = d["mean_level"], d["above_assembly"], d["below_trilinear"]
    out = []
    between = [lab for lab in above if above[lab] >= 0 and below[lab] >= 0]
    out.append(
        f"Mean level over the {d['pixels']:,} pixels: "
        + ", ".join(f"{lab} {mean[lab]:.3f}" for lab in mean) + ". "
        + f"The paper puts FFM between footprint assembly and trilinear; here {len(between)} of {len(above)} "
        + "FFM modes lie there (mean level difference at least 0 to footprint assembly and to trilinear"
        + (f": {', '.join(between)}" if between else "") + ")."
    )
    gaps = [above[s.label] for s in FFM]
    narrowing = all(a >= b for a, b in zip(gaps, gaps[1:]))
    out.append(
        "Mean level above footprint assembly's, per pixel: "
        + ", ".join(f"{s.label} {fmt(above[s.label])}" for s in FFM)
        + ("; it narrows as M grows, as the paper says." if narrowing
           else "; it does not narrow steadily as M grows, unlike the paper's figures.")
    )
    return out


def _switch_table(d) -> list[str]:
    labels = list(d["switch_scanline"])
    ks = sorted({k for v in d["switch_scanline"].values() for k in v})
    lines = ["| below level | " + " | ".join(labels) + " |", "|---:|" + "---:|" * len(labels)]
    for k in ks:
        cells = [d["switch_scanline"][lab].get(k) for lab in labels]
        lines.append(f"| {k} | " + " | ".join("—" if c is None else str(c) for c in cells) + " |")
    return lines


def section(ctx: ReportContext) -> Section:
    """Figs 16-18: level along the pixel order, per scanline, and level maps."""
    scene = scene_of(ctx, "checkerboard")
    title = "MIP level along the pixel order (figs 16-18)"
    if scene is None:
        return Section(title, "This run has no checkerboard scene, the view of the paper's figures 16-18.",
                       {"scene": None})
    ctx.progress(f"levels: {scene.key}")
    d = measure(ctx, scene)
    figs = [_sequence_figure(ctx, scene, d), _scanline_figure(ctx, scene, d), _map_figure(ctx, scene, d)]
    data = {k: v for k, v in d.items() if not k.startswith("_")}
    md = [
        f"The MIP level each mode uses on {scene.title} ({scene.size[1]}x{scene.size[0]} pixels), in the "
        "paper's rendering order: the top row first, each row left to right. Level 0 is the texture itself; "
        "FFM's level is a whole number, trilinear's and footprint assembly's are fractional.",
        "",
        link(ctx, figs[0], "MIP level along the pixel order, one panel per mode"),
        "",
        link(ctx, figs[1], "mean MIP level per scanline, every mode"),
        "",
        link(ctx, figs[2], "MIP level maps, one per mode"),
        "",
        *[f"- {line}" for line in _statements(data)],
        "",
        "The first scanline from the top whose mean level is below k (a smaller number: the mode reaches the "
        "finer level nearer the horizon, earlier in the pixel order):",
        "",
        *_switch_table(data),
    ]
    return Section(title, "\n".join(md), data)
