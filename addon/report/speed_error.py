"""Speed against error: per scene, every mode and peer as one point (ns/pixel
on one thread against RMSE over the masked pixels, log-log), the Pareto
front drawn and its members named; and one summary plot over all scenes.

A point is on the Pareto front when no other point is at most as slow and at
most as wrong, and better in one of them (both are minimised). The
reference (error 0 by definition) is not a point.
"""

from __future__ import annotations

import math

from . import measure
from .context import FFMIP, ReportContext, Section

#: Okabe & Ito's colour-blind-safe palette (with a grey), one colour per ffmip mode.
PALETTE = ("#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7", "#000000", "#999999")
#: Markers: ffmip's modes are filled circles; each peer family gets the next marker, hollow.
MARKERS = ("o", "s", "^", "D", "v", "P")
DPI = 110
#: The summary's baseline: each mode's cost and error over this mode's on the same scene.
BASELINE = "trilinear"


def pareto(points: dict[str, tuple[float, float]]) -> list[str]:
    """The labels of the non-dominated points of {label: (cost, error)}
    (both minimised), in increasing cost."""
    order = sorted(points, key=lambda k: points[k])
    front, best = [], math.inf
    for k in order:
        cost, err = points[k]
        if err < best or (front and points[front[-1]] == (cost, err)):
            front.append(k)
            best = min(best, err)
    return front


def scene_points(scene_measures: dict) -> dict[str, tuple[float, float]]:
    """{label: (ns/pixel, RMSE)} of one scene's measurements, for every mode
    and peer that was timed and has a nonzero error."""
    return {label: (m["cost_ns"], m["all"]["rmse"]) for label, m in scene_measures.items()
            if m["cost_ns"] is not None and m["all"]["rmse"]}


def _style(label: str, family: str, modes: list[str], families: list[str]) -> dict:
    if family == FFMIP:
        mode = label.split(" ")[0]
        return {"color": PALETTE[modes.index(mode) % len(PALETTE)], "marker": MARKERS[0]}
    return {"color": "white", "marker": MARKERS[1 + families.index(family) % (len(MARKERS) - 1)]}


def _plot(path, title: str, points: dict, families: dict, front: list[str], xlabel: str, ylabel: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    modes = sorted({k.split(" ")[0] for k, f in families.items() if f == FFMIP})
    peers = sorted({f for f in families.values() if f != FFMIP})
    fig, ax = plt.subplots(figsize=(7.0, 4.8), dpi=DPI)
    shown = set()
    for label, (x, y) in points.items():
        fam = families[label]
        st = _style(label, fam, modes, peers)
        legend = label.split(" ")[0] if fam == FFMIP else fam
        ax.scatter([x], [y], s=28, edgecolors="black", linewidths=0.4, zorder=3,
                   label=None if legend in shown else legend, **st)
        shown.add(legend)
    fx = [points[k][0] for k in front]
    fy = [points[k][1] for k in front]
    ax.step(fx, fy, where="post", color="#555555", linewidth=1.0, linestyle="--", zorder=2, label="Pareto front")
    for k in front:
        ax.annotate(k, points[k], textcoords="offset points", xytext=(4, 3), fontsize=6.5)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", linewidth=0.3, alpha=0.5)
    ax.legend(fontsize=6.5, loc="best", framealpha=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _summary(table: dict) -> dict[str, dict]:
    """{label: {cost_ratio, error_ratio, scenes}}: the geometric means over
    the scenes where both it and the baseline were measured of its cost and
    RMSE over the baseline's."""
    logs: dict[str, list] = {}
    for scene_measures in table.values():
        base = scene_measures.get(BASELINE)
        pts = scene_points(scene_measures)
        if base is None or BASELINE not in pts:
            continue
        bx, by = pts[BASELINE]
        for label, (x, y) in pts.items():
            logs.setdefault(label, []).append((math.log(x / bx), math.log(y / by)))
    return {label: {"cost_ratio": math.exp(sum(a for a, _ in v) / len(v)),
                    "error_ratio": math.exp(sum(b for _, b in v) / len(v)), "scenes": len(v)}
            for label, v in logs.items()}


def section(ctx: ReportContext) -> Section:
    """The speed-error plots, one per scene and the summary, with each
    scene's Pareto front as a table."""
    table = measure.measures(ctx)
    lines = ["Each point is one mode on one scene: x its median ns/pixel on one thread (for a peer that renders "
             "whole frames, seconds per frame over the pixels), y its RMSE against `reference` over the masked "
             "pixels (scene-linear units). The dashed line is the Pareto front; its members are named.", ""]
    data = {"pareto": {}, "points": {}}
    families_all = {}
    for scene in ctx.scenes:
        m = table[scene.key]
        points = scene_points(m)
        families = {k: m[k]["family"] for k in points}
        families_all.update(families)
        front = pareto(points)
        data["pareto"][scene.key] = front
        data["points"][scene.key] = {k: {"ns_per_pixel": x, "rmse": y} for k, (x, y) in points.items()}
        path = ctx.figure(f"speed-error-{scene.slug}")
        _plot(path, f"{scene.key}: {scene.title} ({scene.pixel_count} px)", points, families, front,
              "ns per pixel, one thread (log)", "RMSE vs reference, masked pixels (scene-linear, log)")
        lines += [f"### {scene.key}", "", f"![speed against error on {scene.key}](figures/{path.name})", "",
                  "Pareto front: " + ", ".join(f"{k} ({points[k][0]:.0f} ns, {points[k][1]:.4f})" for k in front), ""]
    summary = _summary(table)
    data["summary"] = summary
    if summary:
        pts = {k: (v["cost_ratio"], v["error_ratio"]) for k, v in summary.items()}
        front = pareto(pts)
        data["summary_pareto"] = front
        path = ctx.figure("speed-error-summary")
        _plot(path, f"all scenes: geometric mean over scenes of cost and RMSE over {BASELINE}'s", pts,
              {k: families_all[k] for k in pts}, front, f"ns per pixel over {BASELINE}'s (log)",
              f"RMSE over {BASELINE}'s (log)")
        lines[2:2] = ["### All scenes", "", f"![speed against error, all scenes](figures/{path.name})", "",
                      "Pareto front of the summary: " + ", ".join(front), ""]
    return Section("Speed against error", "\n".join(lines), data)
