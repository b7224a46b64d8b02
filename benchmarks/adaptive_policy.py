"""ffm_adaptive's policy against the paper's Fig. 9, and what it costs.

The paper (section 3, Fig. 9) filters 275,334 pixels of its checkerboard
scene: 246,678 (89.6 %) with trilinear, 28,656 (10.4 %) with FFM, 8,836
(3.2 %) of those with two windows (between M and 2 M texels). Its figure's
view is not given exactly; the numbers here are measured on the demo's view
(``python -m ffmip demo``: ffmip.blender.scenes.checkerboard, 600 x 600, a
1024-texel checkerboard of 16 squares, M = 16), through
``ffmip.blender.footprints`` with ``--scene blender`` or through its
analytic twin ``ffmip.synthetic.plane_view`` with ``--scene analytic`` (the
two differ by the pixels at the clip distance: 292,200 against 291,600).

Prints, in order:

1. the path distribution per (isotropy_limit, two_window_limit) beside the
   paper's: trilinear counts bilinear too (the paper's level-0 rule), FFM
   counts every non-trilinear path, and "other" names its parts (collapsed,
   midline, level fallback, degenerate);
2. per setting, RMSE against ``reference`` on the minified pixels
   (ffmip.metrics) and ns/pixel on one thread, on every standard set
   (ffmip.synthetic.standard_sets, on the checkerboard texture) and on the
   scene, beside trilinear and ffm: the speed-against-error table, with
   the candidates for ``preset="best"`` (isotropy_limit, two_window_limit,
   snapping, midline_width);
3. every config over all sets: geometric means of its RMSE and time ratios
   to trilinear, its place on their Pareto front, and the front's config
   with the smallest product of the two (how ``preset="best"`` was chosen;
   the scene is a set of its own with --scene blender only, the analytic
   view being the grazing_plane set);
4. the near-field staircase: RMSE against ``reference`` on the scene's
   pixels whose centre lies within one texel (of the pixel's trilinear
   level) of a checker edge, at levels 0-1, for trilinear, ffm,
   ffm_adaptive, ``preset="best"`` and the candidates.

    python benchmarks/adaptive_policy.py [--scene auto|blender|analytic] [--size 600]
        [--footprints 20000] [--repeats 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import ffmip  # noqa: E402
from ffmip import metrics, synthetic  # noqa: E402
from ffmip.metrics import FIG9 as PAPER  # noqa: E402
from ffmip.metrics import fig9_distribution as paper_distribution  # noqa: E402
from ffmip.metrics import path_distribution as distribution  # noqa: E402

#: The demo scene's texture: size in texels, checker squares a side.
TEXTURE, SQUARES = 1024, 16

# The sweep: isotropy_limit x two_window_limit (1: every distorted footprint
# is tried with two windows, the rule before two_window_limit).
ISOTROPY_LIMITS = (1.5, 2.0, 4.0, 8.0, 10.0, 12.0, 16.0, 32.0)
TWO_WINDOW_LIMITS = (1.0, 16.0, 24.0, 32.0, 48.0)
# Settings whose error and cost are measured: (label, mode, options).
COST_CONFIGS = [
    ("trilinear", "trilinear", {}),
    ("ffm M=16", "ffm", {}),
    *[(f"adaptive iso={iso:g} two>{tw:g}", "ffm_adaptive", {"isotropy_limit": iso, "two_window_limit": tw})
      for iso, tw in ((2.0, 1.0), (4.0, 1.0), (8.0, 16.0), (12.0, 1.0), (12.0, 24.0), (16.0, 24.0), (32.0, 24.0))],
    ("preset=best", "ffm_adaptive", {"preset": "best"}),
]

# Candidates for the "best" preset: every combination of the options that
# trade error for cost beyond the paper's (M stays the caller's budget).
CANDIDATES = [
    (f"iso={iso:g} two>{tw:g} {snap[0].upper()} midline<{mw:g}", "ffm_adaptive",
     {"isotropy_limit": iso, "two_window_limit": tw, "snapping": snap, "midline_width": mw})
    for iso in (1.5, 2.0, 3.0, 4.0, 6.0) for tw in (1.0, 4.0, 8.0, 16.0) for snap in ("midpoint", "integer")
    for mw in (0.0, 1.0, 2.0)
]

def scene_quads(kind: str, size: int = 600) -> tuple[np.ndarray, str]:
    """The demo view's masked footprints (N, 4, 2) and a label saying where
    they came from: kind "blender" (bpy's scene and ffmip.blender.footprints),
    "analytic" (ffmip.synthetic.plane_view) or "auto" (blender when bpy
    imports)."""
    if kind in ("auto", "blender"):
        try:
            from ffmip.blender import footprints, scenes
        except ImportError:
            if kind == "blender":
                raise
        else:
            scene = scenes.checkerboard(size=size, texture=TEXTURE, squares=SQUARES)
            fp = footprints(scene)
            return fp.quads[fp.mask], "blender (ffmip.blender.scenes.checkerboard)"
    quads, mask = synthetic.plane_view(size, size)
    return quads[mask], "analytic (ffmip.synthetic.plane_view)"


def edge_pixels(mip, quads: np.ndarray) -> np.ndarray:
    """The near-field staircase's pixels: bool (N,), True where trilinear's
    level is below 2 and the footprint's centre lies within one texel of
    that level of a checker edge (mip: the demo texture, TEXTURE texels a
    side, its squares TEXTURE / SQUARES texels)."""
    tri = ffmip.filter(mip, quads, "trilinear")
    level = tri.level
    # The corner mean in level-0 texels (the centre to within the edges' slope).
    c = quads.mean(axis=1) * TEXTURE
    square = TEXTURE / SQUARES
    d = np.abs((c + square / 2) % square - square / 2).min(axis=1)
    return (level < 2) & (d <= 2.0 ** np.floor(level))


def cost_rows(mip, quads, configs, repeats):
    """Per config: ns/pixel (one thread, median) and RMSE against
    ``reference`` on the minified pixels, and both as ratios to trilinear.
    The timed runs go round-robin over the configs, so a slow spell of the
    machine falls on all of them alike."""
    minified = metrics.minified(mip, quads)
    ref = ffmip.filter(mip, quads[minified], "reference").colors
    for _, mode, kw in configs:  # builds the tables before any timing
        ffmip.filter(mip, quads[:64], mode, **kw)
    times = {label: [] for label, _, _ in configs}
    for _ in range(repeats):
        for label, mode, kw in configs:
            t0 = time.perf_counter()
            ffmip.filter(mip, quads, mode, threads=1, **kw)
            times[label].append(time.perf_counter() - t0)
    rows = []
    for label, mode, kw in configs:
        res = ffmip.filter(mip, quads, mode, **kw)
        rows.append({"config": label, "mode": mode, "options": kw,
                     "ns": float(np.median(times[label])) / len(quads) * 1e9,
                     "rmse": metrics.rmse(res.colors[minified], ref), "texels": float(res.texels.mean())})
    base = next(r for r in rows if r["config"] == "trilinear")
    for r in rows:
        r["time_ratio"] = metrics.ratio(r["ns"], base["ns"])
        r["rmse_ratio"] = metrics.ratio(r["rmse"], base["rmse"])
    return rows


def staircase(mip, quads, configs) -> dict:
    """RMSE against ``reference`` on :func:`edge_pixels`, per config label;
    "pixels": how many."""
    sel = edge_pixels(mip, quads)
    ref = ffmip.filter(mip, quads[sel], "reference").colors
    out = {"pixels": int(sel.sum())}
    for label, mode, kw in configs:
        out[label] = metrics.rmse(ffmip.filter(mip, quads[sel], mode, **kw).colors, ref)
    return out


def pareto(costs: dict, labels) -> list[dict]:
    """Per label: the geometric means over the sets in ``costs`` (set name ->
    :func:`cost_rows` rows) of its RMSE and time ratios to trilinear, and
    whether it is on the Pareto front of the labels (no other is at least as
    good in both and better in one). Sorted by mean RMSE ratio."""
    out = []
    for label in labels:
        rows = [next(r for r in rs if r["config"] == label) for rs in costs.values()]
        out.append({"config": label, "options": rows[0]["options"],
                    "rmse_ratio": float(np.exp(np.mean([np.log(r["rmse_ratio"]) for r in rows]))),
                    "time_ratio": float(np.exp(np.mean([np.log(r["time_ratio"]) for r in rows])))})
    for a in out:
        a["front"] = not any(b["rmse_ratio"] <= a["rmse_ratio"] and b["time_ratio"] <= a["time_ratio"]
                             and (b["rmse_ratio"], b["time_ratio"]) != (a["rmse_ratio"], a["time_ratio"]) for b in out)
    return sorted(out, key=lambda r: r["rmse_ratio"])


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def print_sweep(mip, quads, source):
    paper = paper_distribution()
    print(f"\n## Path distribution: {len(quads):,} pixels of the demo view, {source}, M=16\n")
    print(f"Paper (Fig. 9): {PAPER['pixels']:,} pixels; trilinear {_pct(paper['trilinear'])} %, "
          f"FFM {_pct(paper['ffm_total'])} % (one window {_pct(paper['ffm'])} %, two windows "
          f"{_pct(paper['two_windows'])} %).\n")
    print("| isotropy_limit | two_window_limit | trilinear % | FFM % | one window % | two windows % | other % "
          "| other paths | Δ trilinear | Δ FFM | Δ two windows |")
    print("|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|")
    sweep = []
    for iso in ISOTROPY_LIMITS:
        for tw in TWO_WINDOW_LIMITS:
            d = distribution(ffmip.filter(mip, quads, "ffm_adaptive", isotropy_limit=iso, two_window_limit=tw).path)
            sweep.append({"isotropy_limit": iso, "two_window_limit": tw, **d})
            other = ", ".join(f"{k.lower()} {_pct(v)}" for k, v in sorted(d["other"].items()))
            delta = [100 * (d[k] - paper[k]) for k in ("trilinear", "ffm_total", "two_windows")]
            print(f"| {iso:g} | {tw:g} | {_pct(d['trilinear'])} | {_pct(d['ffm_total'])} | {_pct(d['ffm'])} "
                  f"| {_pct(d['two_windows'])} | {_pct(sum(d['other'].values()))} | {other} | "
                  + " | ".join(f"{v:+.1f}" for v in delta) + " |")
    default = distribution(ffmip.filter(mip, quads, "ffm_adaptive").path)
    o = ffmip.FilterOptions()
    print(f"\nDefaults (isotropy_limit {o.isotropy_limit:g}, two_window_limit {o.two_window_limit:g}): "
          f"trilinear {_pct(default['trilinear'])} %, FFM {_pct(default['ffm_total'])} %, two windows "
          f"{_pct(default['two_windows'])} %, other "
          + ", ".join(f"{k.lower()} {_pct(v)} %" for k, v in sorted(default["other"].items())))
    return sweep


def print_costs(title, rows, n):
    print(f"\n### {title}: {n:,} footprints\n")
    print("| config | ns/px 1 thread | texels/px | RMSE (minified) | time / trilinear | RMSE / trilinear |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['config']} | {r['ns']:.1f} | {r['texels']:.1f} | {r['rmse']:.5f} | {r['time_ratio']:.2f} "
              f"| {r['rmse_ratio']:.3f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", choices=["auto", "blender", "analytic"], default="auto",
                    help="where the demo view's footprints come from (auto: blender when bpy imports)")
    ap.add_argument("--size", type=int, default=600, help="the demo view's width and height in pixels")
    ap.add_argument("--footprints", type=int, default=20000, help="footprints per synthetic set")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per config (median reported)")
    ap.add_argument("--json", help="also write the measurements here")
    args = ap.parse_args()

    print(f"# ffmip {ffmip.__version__}: ffm_adaptive's policy against the paper's Fig. 9")
    mip = ffmip.MipMap(synthetic.checkerboard(TEXTURE, SQUARES))
    quads, source = scene_quads(args.scene, args.size)
    out = {"source": source, "sweep": print_sweep(mip, quads, source), "costs": {}}

    print("\n## Speed against error (checkerboard texture; one thread)")
    sets = synthetic.standard_sets(TEXTURE, n=args.footprints)
    if not source.startswith("analytic"):  # the analytic view is the grazing_plane set already
        sets["scene"] = quads
    for name, q in sets.items():
        rows = cost_rows(mip, q, COST_CONFIGS + CANDIDATES, args.repeats)
        out["costs"][name] = rows
        print_costs(name, rows, len(q))

    front = pareto(out["costs"], [label for label, _, _ in COST_CONFIGS + CANDIDATES])
    out["pareto"] = front
    print(f"\n## Over all {len(out['costs'])} sets: geometric means of the ratios to trilinear "
          "(front: on the Pareto front)\n")
    print("| config | RMSE / trilinear | time / trilinear | front |")
    print("|---|---:|---:|---|")
    for r in front:
        print(f"| {r['config']} | {r['rmse_ratio']:.3f} | {r['time_ratio']:.2f} | {'yes' if r['front'] else ''} |")
    # The rule preset="best" was chosen by: on the front, the smallest product of
    # the two ratios (the best error for its cost, on a log scale).
    pick = min((r for r in front if r["front"]), key=lambda r: r["rmse_ratio"] * r["time_ratio"])
    print(f"\nOn the front, smallest RMSE ratio x time ratio: {pick['config']} "
          f"({pick['rmse_ratio'] * pick['time_ratio']:.3f}). FilterOptions.preset \"best\" is the candidate that "
          "came out on the front, and first or close to it by this product, in repeated runs.\n")

    st = staircase(mip, quads, COST_CONFIGS + CANDIDATES)
    out["staircase"] = st
    print(f"\n## Near-field staircase: {st['pixels']:,} scene pixels within a texel of a checker edge, "
          "levels 0-1 (RMSE against reference)\n")
    print("| config | RMSE | / trilinear |")
    print("|---|---:|---:|")
    for label, _, _ in COST_CONFIGS + CANDIDATES:
        print(f"| {label} | {st[label]:.5f} | {metrics.ratio(st[label], st['trilinear']):.3f} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
