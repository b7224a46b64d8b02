"""Speed against error for every filter mode, measured in one run.

For each standard footprint set (ffmip.synthetic.standard_sets: isotropic,
anisotropic 4:1 and 16:1, the 600 x 600 grazing plane) and two 1024 x 1024
RGBA float textures (the paper's checkerboard, photograph-like value noise),
prints per mode: ns/pixel on one thread and on all threads (medians of
--repeats rounds over all modes), texels fetched per pixel, RMSE against ``reference`` on the
minified pixels (ffmip.metrics: trilinear level > 0), and both as ratios to
trilinear. Then every claim and target of ffmip's targets.toml beside what was
measured.

By default the timed runs go round-robin over the modes, so each call starts
with the caches holding another mode's data (a cold start); --order per-mode
runs each mode's calls back to back instead, so they find the texels of their
own footprints still cached (a renderer's steady state). The random sets'
ratios differ between the two; the grazing plane's hardly do.

    python benchmarks/filter_modes.py [--repeats 3] [--order per-mode] [--json out.json]
        [--footprints 20000] [--size 1024] [--plane 600]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

# Before numpy loads: OpenBLAS's idle worker threads spin for a while after any
# BLAS call and would compete with the all-threads timings. Nothing here needs them.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import ffmip  # noqa: E402
from ffmip import metrics, synthetic  # noqa: E402

# (label, mode, keyword arguments)
CONFIGS = [
    ("nearest", "nearest", {}),
    ("bilinear", "bilinear", {}),
    ("trilinear", "trilinear", {}),
    ("footprint_assembly", "footprint_assembly", {}),
    ("ffm M=8", "ffm", {"M": 8}),
    ("ffm M=16", "ffm", {"M": 16}),
    ("ffm M=16 float", "ffm", {"M": 16, "weights": "float"}),
    ("ffm M=16 I", "ffm", {"M": 16, "snapping": "integer"}),
    ("ffm M=16 box", "ffm", {"M": 16, "collapsed": "box"}),
    ("ffm M=16 midline<1", "ffm", {"M": 16, "midline_width": 1.0}),
    ("ffm M=32", "ffm", {"M": 32}),
    ("ffm M=32 I", "ffm", {"M": 32, "snapping": "integer"}),
    ("ffm M=64", "ffm", {"M": 64}),
    ("ffm_adaptive M=16", "ffm_adaptive", {"M": 16}),
    ("ffm_adaptive M=16 I", "ffm_adaptive", {"M": 16, "snapping": "integer"}),
    ("ffm_exact M=16", "ffm_exact", {"M": 16}),
    ("ffm_exact M=16 fit", "ffm_exact", {"M": 16, "exact_window": "fit"}),
    ("ffm_exact M=32", "ffm_exact", {"M": 32}),
    ("ewa", "ewa", {}),
    ("supersample 8x8", "supersample", {"supersample": 8}),
    ("reference", "reference", {}),
]


def timings(mip, quads, repeats, order="round-robin"):
    """Median seconds per config on one thread and on all threads. Round-robin:
    the repeats go over all configs in turn, so a slow spell of the machine
    falls on every mode alike and the ratios stay fair. Per-mode: each config's
    repeats back to back, one thread and all threads alternating."""
    runs = {(label, threads): [] for label, _, _ in CONFIGS for threads in (1, 0)}

    def run(label, mode, kw):
        for threads in (1, 0):
            t0 = time.perf_counter()
            ffmip.filter(mip, quads, mode, threads=threads, **kw)
            runs[label, threads].append(time.perf_counter() - t0)

    if order == "round-robin":
        for _ in range(repeats):
            for config in CONFIGS:
                run(*config)
    else:
        for config in CONFIGS:
            for _ in range(repeats):
                run(*config)
    return {key: float(np.median(v)) for key, v in runs.items()}


def measure(mip, quads, repeats, order):
    """Rows for one texture and footprint set."""
    minified = metrics.minified(mip, quads)
    ref = ffmip.filter(mip, quads[minified], "reference").colors
    # Warm-up: builds every table this batch needs, so no timing includes it.
    for _, mode, kw in CONFIGS:
        ffmip.filter(mip, quads[:64], mode, **kw)
    rows = []
    times = timings(mip, quads, repeats, order)
    for label, mode, kw in CONFIGS:
        t1, tn = times[label, 1], times[label, 0]
        res = ffmip.filter(mip, quads, mode, **kw)
        sub = ffmip.filter(mip, quads[minified], mode, **kw)
        codes, counts = np.unique(sub.path, return_counts=True)
        rows.append(
            {
                "config": label,
                "mode": mode,
                "options": kw,
                "ns_1": t1 / len(quads) * 1e9,
                "ns_all": tn / len(quads) * 1e9,
                "texels": float(res.texels.mean()),
                "rmse": metrics.rmse(sub.colors, ref),
                # share of the minified pixels per path (ffmip.FilterPath names)
                "paths": {ffmip.FilterPath(int(c)).name: int(n) / len(sub.path) for c, n in zip(codes, counts)},
            }
        )
    base = next(r for r in rows if r["config"] == "trilinear")
    for r in rows:
        r["time_ratio"] = metrics.ratio(r["ns_1"], base["ns_1"])
        r["rmse_ratio"] = metrics.ratio(r["rmse"], base["rmse"])
        r["thread_speedup"] = r["ns_1"] / r["ns_all"]
        r["mpx_per_s"] = 1e3 / r["ns_1"]
    return rows, int(minified.sum())


def copy_ns(quads, repeats):
    """ns/pixel of copying the quads (64 bytes a pixel) with numpy: the memory
    traffic every mode pays before any filtering, for scale."""
    dst = np.empty_like(quads)
    times = []
    for _ in range(max(repeats, 3)):
        t0 = time.perf_counter()
        np.copyto(dst, quads)
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) / len(quads) * 1e9


def set_table(title, rows, pixels, minified, copy) -> str:
    """One texture and set: every config's row and its paths, as markdown."""
    out = [f"\n### {title}: {pixels:,} footprints, {minified:,} minified\n",
           f"Copying the quads alone (numpy, 64 bytes a pixel): {copy:.1f} ns/px.\n",
           "| mode | ns/px 1 thread | ns/px all | speed-up | texels/px | RMSE (minified) | time / trilinear "
           "| RMSE / trilinear |",
           "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        out.append(
            f"| {r['config']} | {r['ns_1']:.1f} | {r['ns_all']:.1f} | {r['thread_speedup']:.2f}x | {r['texels']:.1f} "
            f"| {r['rmse']:.5f} | {r['time_ratio']:.2f} | {r['rmse_ratio']:.3f} |"
        )
    out.append("\nPaths on the minified pixels (share of pixels):\n")
    for r in rows:
        if len(r["paths"]) > 1 or r["config"].startswith("ffm"):
            out.append(f"- {r['config']}: " + ", ".join(f"{k} {v:.1%}" for k, v in sorted(r["paths"].items())))
    return "\n".join(out)


def measured(results, tex, fset, cfg, key):
    """One measurement (key of a row of measure()) of config cfg on texture tex, set fset."""
    return next(r[key] for r in results[tex][fset]["rows"] if r["config"] == cfg)


def summary(results):
    """One line per texture and set: RMSE and time as ratios to trilinear."""
    print("\n### Summary (RMSE on minified pixels and time, as ratios to trilinear in the same run)\n")
    print("| texture | set | M=8 | M=16 | M=16 I | M=16 box | M=16 midline<1 | M=32 | M=32 I | FA | ffm_exact M=16 "
          "| ffm M=16 time | M=16 I time | midline<1 time | ffm_exact time | trilinear Mpx/s (1 thread) "
          "| trilinear 2-thread speed-up |")
    print("|---|---|" + "---:|" * 15)
    for tex in results:
        for fset in results[tex]:
            rmse_ratios = [measured(results, tex, fset, c, "rmse_ratio") for c in
                           ("ffm M=8", "ffm M=16", "ffm M=16 I", "ffm M=16 box", "ffm M=16 midline<1", "ffm M=32",
                            "ffm M=32 I", "footprint_assembly", "ffm_exact M=16")]
            times = [measured(results, tex, fset, c, "time_ratio")
                     for c in ("ffm M=16", "ffm M=16 I", "ffm M=16 midline<1", "ffm_exact M=16")]
            mpx = 1e3 / measured(results, tex, fset, "trilinear", "ns_1")
            sp = measured(results, tex, fset, "trilinear", "thread_speedup")
            cells = [f"{v:.2f}" for v in rmse_ratios + times] + [f"{mpx:.1f}", f"{sp:.2f}"]
            print(f"| {tex} | {fset} | " + " | ".join(cells) + " |")


def row_of(results, tex, fset, config):
    """The row of measure() whose mode and options are ``config`` ({"mode": ..., options...})."""
    options = {k: v for k, v in config.items() if k != "mode"}
    for r in results[tex][fset]["rows"]:
        if r["mode"] == config["mode"] and r["options"] == options:
            return r
    raise KeyError(f"no benchmark config runs {config}: add it to CONFIGS")


def target_table(results, targets=None) -> str:
    """Every filter_modes target of targets.toml against the measurements,
    per texture and set, as a markdown table."""
    targets = [t for t in (targets or metrics.targets()) if t.benchmark == "filter_modes"
               and (os.cpu_count() or 1) >= t.min_cpus]
    lines = ["| claim or target | source | bound | " + " | ".join(
        f"{tex} {fset}" for tex in results for fset in results[tex]) + " |"]
    lines.append("|---|---|---|" + "---:|" * sum(len(results[tex]) for tex in results))
    for t in targets:
        cells = []
        for tex in results:
            for fset in results[tex]:
                value = t.value(lambda spec, measure: row_of(results, tex, fset, spec)[measure])
                cells.append(f"{value:.3f} {'yes' if t.holds(value) else '**no**'}")
        lines.append(f"| {t.text} | {t.source} | {t.bound()} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def claims(results):
    """The paper's claims and the project's targets against the measurements."""
    print("\n### Claims and targets (ratios to the named baseline in the same run; "
          "RMSE on the minified pixels)\n")
    print(target_table(results))


def footprint_sets(size, n, plane):
    """The standard sets for a size x size texture, n random footprints each,
    the grazing plane rendered at plane x plane pixels."""
    sets = synthetic.standard_sets(size, n=n)
    if plane != 600:
        quads, mask = synthetic.plane_view(plane, plane)
        sets["grazing_plane"] = quads[mask]
    return sets


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per mode (median reported)")
    ap.add_argument("--footprints", type=int, default=20000, help="footprints per random set")
    ap.add_argument("--size", type=int, default=1024, help="texture side in texels")
    ap.add_argument("--plane", type=int, default=600, help="grazing plane's side in pixels")
    ap.add_argument("--order", choices=["round-robin", "per-mode"], default="round-robin",
                    help="round-robin: timed runs go over all modes in turn (cold caches); "
                    "per-mode: each mode's runs back to back (warm caches)")
    ap.add_argument("--json", help="also write the measurements here")
    args = ap.parse_args()

    print(f"# ffmip {ffmip.__version__}: filter modes, speed against error")
    print(f"\n{platform.processor() or platform.machine()}, {os.cpu_count()} hardware threads, Python {platform.python_version()}, numpy {np.__version__}; timed runs {args.order}")
    textures = {
        "checkerboard": synthetic.checkerboard(args.size, 16),
        "value_noise": synthetic.value_noise(args.size),
    }
    sets = footprint_sets(args.size, args.footprints, args.plane)
    results = {}
    tables = []
    for tname, tex in textures.items():
        mip = ffmip.MipMap(tex)
        results[tname] = {}
        for sname, quads in sets.items():
            rows, minified = measure(mip, quads, args.repeats, args.order)
            copy = copy_ns(quads, args.repeats)
            results[tname][sname] = {"rows": rows, "footprints": len(quads), "minified": minified, "copy_ns": copy}
            tables.append(set_table(f"{tname} / {sname}", rows, len(quads), minified, copy))
    # The overview first; each set's rows after it.
    summary(results)
    claims(results)
    print("\n".join(tables))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
