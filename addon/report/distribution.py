"""Two of the paper's tables from this run: the distribution of
``ffm_adaptive``'s pixels over its filter paths on the checkerboard scene
beside the paper's for its Fig. 9, and Table 1 (the weighting tables'
sizes) from the generator, :mod:`ffmip.tables`.

The paper (section 3) filtered 275,334 pixels: 246,678 with trilinear,
28,656 with FFM, 8,836 of those with two windows (between M and 2 M
texels). Its view is not given exactly; ours is the checkerboard scene of
this run. The paths are grouped as the paper counts them
(:func:`ffmip.metrics.path_distribution`): trilinear includes bilinear at
level 0, FFM every other path.
"""

from __future__ import annotations

from .. import metrics, tables
from .context import ReportContext, Section
from .plotting import ADAPTIVE, COLOURS, link, pyplot, save, scene_of

#: "Agrees with the paper": within this many percentage points, per share.
TOLERANCE_POINTS = {"trilinear": 2.0, "ffm_total": 2.0, "two_windows": 1.5}
#: The rows compared with the paper: (key, name). "one_window" is the
#: paper's FFM less its two-window pixels: every FFM path but two windows.
ROWS = (("trilinear", "trilinear (bilinear included)"), ("ffm_total", "FFM, every path"),
        ("one_window", "FFM with M texels (every path but two windows)"),
        ("two_windows", "FFM, two windows (M to 2 M texels)"))


def pixel_distribution(ctx: ReportContext, scene) -> dict:
    """ffm_adaptive's path shares on ``scene`` and the paper's (fractions),
    with the difference in percentage points and whether each is within
    :data:`TOLERANCE_POINTS`."""
    r = ctx.result(scene, ADAPTIVE)
    ours = metrics.path_distribution(r.path)
    paper = metrics.fig9_distribution()
    ours["one_window"] = ours["ffm_total"] - ours["two_windows"]
    paper["one_window"] = paper["ffm"]
    delta = {k: 100 * (ours[k] - paper[k]) for k, _ in ROWS}
    return {
        "scene": scene.key,
        "mode": ADAPTIVE.label,
        "pixels": int(len(r.path)),
        "paper_pixels": metrics.FIG9["pixels"],
        "ours": ours,
        "paper": paper,
        "delta_points": delta,
        "agrees": {k: abs(delta[k]) <= t for k, t in TOLERANCE_POINTS.items()},
    }


def _distribution_table(d) -> list[str]:
    n, pn = d["pixels"], d["paper_pixels"]
    lines = ["| pixels | paper | paper % | this run | this run % | difference (points) |",
             "|---|---:|---:|---:|---:|---:|",
             f"| filtered | {pn:,} | 100 | {n:,} | 100 | |"]
    for key, name in ROWS:
        p, o = d["paper"][key], d["ours"][key]
        lines.append(f"| {name} | {round(p * pn):,} | {100 * p:.1f} | {round(o * n):,} | {100 * o:.1f} "
                     f"| {d['delta_points'][key]:+.1f} |")
    parts = {"ffm (through the tables)": d["ours"]["ffm"], **{k.lower(): v for k, v in d["ours"]["other"].items()}}
    for name, share in parts.items():
        lines.append(f"| of those with M texels: {name} | — | — | {round(share * n):,} | {100 * share:.1f} | |")
    return lines


def _distribution_figure(ctx, d):
    plt = pyplot()
    parts = [("trilinear", "trilinear"), ("ffm", "FFM one window"), ("two_windows", "FFM two windows")]
    fig, ax = plt.subplots(figsize=(6.5, 1.9), layout="constrained")
    for row, (who, shares) in enumerate((("paper (Fig. 9)", d["paper"]), ("this run", d["ours"]))):
        left = 0.0
        values = [shares[k] for k, _ in parts] + [sum(shares["other"].values())]
        names = [name for _, name in parts] + ["FFM other paths"]
        for k, (v, name) in enumerate(zip(values, names)):
            ax.barh(row, 100 * v, left=100 * left, color=COLOURS[k], label=name if row == 0 else None)
            left += v
    ax.set_yticks([0, 1], ["paper (Fig. 9)", "this run"])
    ax.set_xlabel("share of the filtered pixels (%)")
    ax.set_xlim(0, 100)
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.45))
    ax.set_title(f"{d['mode']}: pixels per filter path", fontsize=9)
    return save(fig, ctx.figure("distribution-paths"))


def table1() -> dict:
    """Table 1 from the generator: every table's sizes
    (:func:`ffmip.tables.table_sizes`), how many of the paper's figures the
    built structures reproduce, and the premise misses
    (:func:`ffmip.tables.premise_misses`)."""
    rows = tables.table_sizes()
    listed = [r for r in rows if r["paper_weights"] is not None]
    return {
        "rows": [{**r, "shape": list(r["shape"]), "grid": list(r["grid"])} for r in rows],
        "paper_rows": len(listed),
        "weights_match": sum(r["weights"] == r["paper_weights"] for r in listed),
        "pointers_match": sum(r["pointers"] == r["paper_pointers"] for r in listed),
        # where the paper's figure differs from the built count, does the paper's own closed form side with it?
        "differing": sum((r["weights"] != r["paper_weights"]) + (r["pointers"] != r["paper_pointers"]) for r in listed),
        "differing_built_is_formula": sum(
            (r["weights"] != r["paper_weights"] and r["weights"] == r["formula_weights"])
            + (r["pointers"] != r["paper_pointers"] and r["pointers"] == r["formula_pointers"]) for r in listed),
        "premise_misses": tables.premise_misses(),
    }


def _table1_lines(t) -> list[str]:
    lines = ["| M | kind | texels | n | B | W built | W paper | pointers built | pointers paper | complete |",
             "|---:|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in t["rows"]:
        if r["paper_weights"] is None:
            continue
        a, b = r["shape"]
        kind = "MS" if r["snapping"] == "midpoint" else "I"
        marks = ["" if r[k] == r["paper_" + k] else " ≠" for k in ("weights", "pointers")]
        lines.append(f"| {r['M']} | {kind} | {a}x{b} | {r['positions']} | {r['border']} | {r['weights']:,}{marks[0]} "
                     f"| {r['paper_weights']:,} | {r['pointers']:,}{marks[1]} | {r['paper_pointers']:,} "
                     f"| {r['complete_weights']:,} |")
    lines += ["", "| M | kind | pixels through a table | the paper's W has no entry | share |", "|---:|---|---:|---:|---:|"]
    for r in t["premise_misses"]:
        kind = "MS" if r["snapping"] == "midpoint" else "I"
        share = r["missed"] / r["pixels"] if r["pixels"] else 0.0
        lines.append(f"| {r['M']} | {kind} | {r['pixels']:,} | {r['missed']:,} | {share:.1%} |")
    return lines


def section(ctx: ReportContext) -> Section:
    """Fig. 9's pixel distribution and Table 1."""
    title = "Pixel distribution of ffm_adaptive (Fig. 9) and Table 1"
    md, data = [], {}
    scene = scene_of(ctx, "checkerboard")
    if scene is None:
        md.append("This run has no checkerboard scene, the view of the paper's distribution.")
    else:
        ctx.progress(f"distribution: {scene.key}")
        d = pixel_distribution(ctx, scene)
        data["distribution"] = d
        fig = _distribution_figure(ctx, d)
        met = [k for k, ok in d["agrees"].items() if ok]
        md += [
            f"{d['mode']} on {scene.title} ({d['pixels']:,} pixels; the paper's view had "
            f"{d['paper_pixels']:,}), its pixels counted per filter path as the paper counts them for Fig. 9.",
            "",
            link(ctx, fig, "share of pixels per filter path, the paper's and this run's"),
            "",
            *_distribution_table(d),
            "",
            f"Within {', '.join(f'{v:g}' for v in TOLERANCE_POINTS.values())} points of the paper (trilinear, "
            f"FFM, two windows): {len(met)} of {len(d['agrees'])} shares"
            + (f" ({', '.join(met)})" if met else "") + ".",
        ]
    ctx.progress("distribution: Table 1")
    t = table1()
    data["table1"] = t
    md += [
        "",
        "Table 1, counted from the structures `ffmip.tables` builds (the paper's structure: W sized by its "
        "premise that two corners of every triangle lie on the window's border; three pointer stages), beside "
        "the paper's figures (≠: they differ). `complete`: the sorted-triple "
        "table filtering uses, every triangle. The second table: the 600x600 grazing-plane view's pixels "
        "filtered through a table, and those for which one of FFM's triangles has fewer than two corners on the "
        "border, so the paper's W has no entry.",
        "",
        *_table1_lines(t),
        "",
        f"The built W matches the paper in {t['weights_match']} of {t['paper_rows']} rows, the pointers in "
        f"{t['pointers_match']} of {t['paper_rows']}. Of the {t['differing']} figures that differ, "
        f"{t['differing_built_is_formula']} equal the paper's own closed forms (W = B(B-1)(n-2)M, pointers = "
        "n + n(n-1) + n(n-1)(n-2)), so there the paper's table, not the structure, is off.",
    ]
    return Section(title, "\n".join(md), data)
