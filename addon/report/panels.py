"""The paper's figures 7-15 as image panels: on the checkerboard and map
scenes, each mode beside the reference, its signed difference from the
reference, and zoomed crops of the region where the modes are furthest
from it.

One figure per scene and mode: the mode's image (sRGB, as ``ffmip.io``
writes previews), the luminance of mode minus reference on a diverging
scale shared by every mode of the scene (so the panels compare), and
:data:`CROPS` crops at whole-pixel zoom, chosen by
:func:`ffmip.sheet.difference_crops` (the windows with the largest summed
difference over all the modes shown). The reference's own figure shows the
same crops.

Beside them, per mode: RMSE against the reference over the scene and over
the crops, and the contrast it keeps, the standard deviation of its
luminance over the reference's (blur lowers it below 1; the paper's
"sharper" is a higher value at the same view). The paper's statements
(section 3) are checked from these: M = 16 better than trilinear and a
little below footprint assembly, M = 32 equal to footprint assembly, on
the map M = 16 already equal to it, and M = 8 sharper than trilinear.
"""

from __future__ import annotations

import numpy as np

from .. import metrics
from ..sheet import difference_crops
from .context import REFERENCE, ReportContext, Section, slug
from .plotting import ADAPTIVE, PAPER_MODES, display, fmt, link, luminance, mask_of, pyplot, save, scene_of

#: The modes shown, after the reference.
MODES = PAPER_MODES + (ADAPTIVE,)
#: The scenes of figures 7-10 (checkerboard) and 11-15 (map).
SCENES = ("checkerboard", "map")
#: Crops per scene.
CROPS = 2
#: "Equal" RMSE, as the page judges the paper's "reaches the quality of":
#: within this fraction of the other's.
EQUAL = 0.10
#: Pixels without a footprint in the difference panel.
UNCOVERED = "#b0b0b0"
#: The difference scale: this percentile of |difference| over every mode.
SCALE_PERCENTILE = 99.5

TRILINEAR, ASSEMBLY, M8, M16, M32 = PAPER_MODES


def crop_size(size: tuple[int, int]) -> int:
    """Side of a crop in pixels: a tenth of the shorter image side, at least 8."""
    return max(8, min(size) // 10)


def measure(ctx: ReportContext, scene) -> dict:
    """Per mode: RMSE over the scene and over the crops, contrast kept; the
    crops; the shared difference scale. The images under "_" keys."""
    mask = mask_of(scene)
    ref = ctx.image(scene, ctx.reference(scene).colors)
    images = {s.label: ctx.image(scene, ctx.result(scene, s).colors) for s in MODES}
    crops = difference_crops(list(images.values()), ref, mask, count=CROPS, size=crop_size(scene.size))
    in_crops = np.zeros_like(mask)
    for c in crops:
        in_crops[c.y : c.y + c.size, c.x : c.x + c.size] = True
    in_crops &= mask
    ref_l = luminance(ref)
    diffs = {label: np.where(mask, luminance(img) - ref_l, np.nan) for label, img in images.items()}
    scale = max(float(np.percentile(np.abs(d[mask]), SCALE_PERCENTILE)) for d in diffs.values()) if mask.any() else 0
    ref_std = float(ref_l[mask].std())
    modes = {}
    for label, img in images.items():
        modes[label] = {
            "rmse": metrics.rmse(img, ref, mask),
            "rmse_crops": metrics.rmse(img, ref, in_crops),
            "contrast": metrics.ratio(float(luminance(img)[mask].std()), ref_std),
        }
    return {
        "scene": scene.key,
        "pixels": int(mask.sum()),
        "crops": [{"x": c.x, "y": c.y, "size": c.size} for c in crops],
        "difference_scale": scale,
        "modes": modes,
        "_crops": crops,
        "_reference": ref,
        "_images": images,
        "_diffs": diffs,
    }


def _show_crops(ax_list, image, crops, mask):
    for k, (ax, c) in enumerate(zip(ax_list, crops)):
        region = np.where(mask[..., None], display(image), 0.0)[c.y : c.y + c.size, c.x : c.x + c.size]
        ax.imshow(region, origin="lower", interpolation="nearest")
        ax.set_title(f"crop {k + 1}: {c.size}x{c.size} pixels", fontsize=7)


def _outline(ax, crops):
    from matplotlib.patches import Rectangle

    for k, c in enumerate(crops):
        ax.add_patch(Rectangle((c.x - 0.5, c.y - 0.5), c.size, c.size, fill=False, ec="#E69F00", lw=0.9))
        ax.text(c.x, c.y + c.size + 1, str(k + 1), color="#E69F00", fontsize=6)


def _figure(ctx, scene, d, label):
    plt = pyplot()
    mask = mask_of(scene)
    crops = d["_crops"]
    is_ref = label == REFERENCE.label
    image = d["_reference"] if is_ref else d["_images"][label]
    cols = 1 + (0 if is_ref else 1) + len(crops)
    fig, axes = plt.subplots(1, cols, figsize=(2.15 * cols + (0.5 if not is_ref else 0), 2.4), squeeze=False,
                             layout="constrained")
    axes = list(axes[0])
    ax = axes.pop(0)
    ax.imshow(np.where(mask[..., None], display(image), 0.0), origin="lower")
    _outline(ax, crops)
    head = label if is_ref else f"{label}: RMSE {fmt(d['modes'][label]['rmse'])}"
    ax.set_title(head, fontsize=7)
    if not is_ref:
        ax = axes.pop(0)
        s = max(d["difference_scale"], 1e-6)
        cmap = plt.get_cmap("RdBu_r").with_extremes(bad=UNCOVERED)
        im = ax.imshow(d["_diffs"][label], origin="lower", cmap=cmap, vmin=-s, vmax=s, interpolation="nearest")
        ax.set_title("luminance minus reference", fontsize=7)
        cb = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.03)
        cb.ax.tick_params(labelsize=6)
        cb.set_label("linear luminance", fontsize=6)
    _show_crops(axes, image, crops, mask)
    for a in fig.axes[: cols]:
        a.set_xticks([])
        a.set_yticks([])
    return save(fig, ctx.figure(f"panel-{scene.slug}-{'reference' if is_ref else slug(label)}"))


def _claims(scene_name: str, modes: dict) -> list[str]:
    r = {label: m["rmse"] for label, m in modes.items()}
    c = {label: m["contrast"] for label, m in modes.items()}

    def equal(a, b):
        return abs(metrics.ratio(r[a], r[b]) - 1) <= EQUAL

    out = []
    if scene_name == "checkerboard":
        better = r[M16.label] < r[TRILINEAR.label]
        below = r[M16.label] > r[ASSEMBLY.label]
        out.append(f"M = 16 better than trilinear and a little below footprint assembly (figs 7-9): RMSE "
                   f"{fmt(r[M16.label])} against {fmt(r[TRILINEAR.label])} and {fmt(r[ASSEMBLY.label])}: "
                   f"{'holds' if better and below else 'does not hold'} here.")
        out.append(f"M = 32 reaches footprint assembly's quality (fig 10): RMSE {fmt(r[M32.label])} against "
                   f"{fmt(r[ASSEMBLY.label])}, ratio {fmt(metrics.ratio(r[M32.label], r[ASSEMBLY.label]))}: "
                   f"{'equal' if equal(M32.label, ASSEMBLY.label) else 'not equal'} within {EQUAL:.0%}.")
    else:
        out.append(f"M = 16 comparable to footprint assembly on the map (figs 12, 14): RMSE {fmt(r[M16.label])} "
                   f"against {fmt(r[ASSEMBLY.label])}, ratio {fmt(metrics.ratio(r[M16.label], r[ASSEMBLY.label]))}: "
                   f"{'equal' if equal(M16.label, ASSEMBLY.label) else 'not equal'} within {EQUAL:.0%}.")
        out.append(f"M = 8 sharper than trilinear (figs 11, 13): contrast kept {fmt(c[M8.label])} against "
                   f"{fmt(c[TRILINEAR.label])}: {'holds' if c[M8.label] > c[TRILINEAR.label] else 'does not hold'}"
                   " here.")
    return out


def _table(modes: dict) -> list[str]:
    lines = ["| mode | RMSE | RMSE in the crops | contrast kept |", "|---|---:|---:|---:|"]
    for label, m in modes.items():
        lines.append(f"| {label} | {fmt(m['rmse'], 4)} | {fmt(m['rmse_crops'], 4)} | {fmt(m['contrast'])} |")
    return lines


def section(ctx: ReportContext) -> Section:
    """Figs 7-15: per scene, every mode beside the reference."""
    title = "Image panels (figs 7-15)"
    scenes = [(name, s) for name, s in ((name, scene_of(ctx, name)) for name in SCENES) if s is not None]
    if not scenes:
        return Section(title, "This run has neither the checkerboard nor the map scene, the views of figs 7-15.",
                       {"scenes": {}})
    md = [
        "Each mode beside the reference (the exact box filter), its signed luminance difference from the "
        "reference (red: brighter, blue: darker; one scale per scene, the "
        f"{SCALE_PERCENTILE:g}th percentile of |difference| over every mode) and {CROPS} crops at whole-pixel "
        "zoom where the modes differ most from the reference (outlined in the image). Contrast kept: the "
        "standard deviation of the mode's luminance over the reference's (blur lowers it).",
    ]
    data = {"scenes": {}}
    for name, scene in scenes:
        ctx.progress(f"panels: {scene.key}")
        d = measure(ctx, scene)
        data["scenes"][scene.key] = {k: v for k, v in d.items() if not k.startswith("_")}
        md += ["", f"### {scene.title}", "", link(ctx, _figure(ctx, scene, d, REFERENCE.label), "the reference")]
        for s in MODES:
            md += ["", link(ctx, _figure(ctx, scene, d, s.label), f"{s.label} beside the reference")]
        md += ["", *_table(d["modes"]), "", "The paper's statements, from these numbers:", ""]
        md += [f"- {line}" for line in _claims(name, d["modes"])]
    return Section(title, "\n".join(md), data)
