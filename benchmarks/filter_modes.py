"""Speed against error for every filter mode, measured in one run.

For each standard footprint set (ffmip.synthetic.standard_sets: isotropic,
anisotropic 4:1 and 16:1, the 600 x 600 grazing plane) and two 1024 x 1024
RGBA float textures (the paper's checkerboard, photograph-like value noise),
prints per mode: ns/pixel on one thread and on all threads (medians of
--repeats rounds over all modes), texels fetched per pixel, RMSE against ``reference`` on the
minified pixels (trilinear level > 0), and both as ratios to trilinear. Then
the paper's claims and the project's targets beside what was measured.

By default the timed runs go round-robin over the modes, so each call starts
with the caches holding another mode's data (a cold start); --order per-mode
runs each mode's calls back to back instead, so they find the texels of their
own footprints still cached (a renderer's steady state). The random sets'
ratios differ between the two; the grazing plane's hardly do.

    python benchmarks/filter_modes.py [--repeats 3] [--order per-mode] [--json out.json]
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
from ffmip import synthetic  # noqa: E402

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


def rmse(a, b):
    return float(np.sqrt(np.mean((a[:, :3] - b[:, :3]) ** 2)))


def measure(mip, quads, repeats, order):
    """Rows for one texture and footprint set."""
    minified = ffmip.filter(mip, quads, "trilinear").level > 0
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
                "ns_1": t1 / len(quads) * 1e9,
                "ns_all": tn / len(quads) * 1e9,
                "texels": float(res.texels.mean()),
                "rmse": rmse(sub.colors, ref),
                # share of the minified pixels per path (ffmip.FilterPath names)
                "paths": {ffmip.FilterPath(int(c)).name: int(n) / len(sub.path) for c, n in zip(codes, counts)},
            }
        )
    base = next(r for r in rows if r["config"] == "trilinear")
    for r in rows:
        r["time_ratio"] = r["ns_1"] / base["ns_1"]
        r["rmse_ratio"] = r["rmse"] / base["rmse"] if base["rmse"] > 0 else float("nan")
        r["thread_speedup"] = r["ns_1"] / r["ns_all"]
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


def print_table(title, rows, pixels, minified, copy):
    print(f"\n### {title}: {pixels:,} footprints, {minified:,} minified\n")
    print(f"Copying the quads alone (numpy, 64 bytes a pixel): {copy:.1f} ns/px.\n")
    print("| mode | ns/px 1 thread | ns/px all | speed-up | texels/px | RMSE (minified) | time / trilinear | RMSE / trilinear |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['config']} | {r['ns_1']:.1f} | {r['ns_all']:.1f} | {r['thread_speedup']:.2f}x | {r['texels']:.1f} "
            f"| {r['rmse']:.5f} | {r['time_ratio']:.2f} | {r['rmse_ratio']:.3f} |"
        )
    print("\nPaths on the minified pixels (share of pixels):\n")
    for r in rows:
        if len(r["paths"]) > 1 or r["config"].startswith("ffm"):
            print(f"- {r['config']}: " + ", ".join(f"{k} {v:.1%}" for k, v in sorted(r["paths"].items())))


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


def claims(results):
    """Paper claims and project targets against the measurements."""
    lines = ["\n### Claims and targets (RMSE on minified pixels, ratios to trilinear in the same run)\n"]
    lines.append("| claim or target | texture | set | measured | holds |")
    lines.append("|---|---|---|---:|---|")

    def row(text, tex, fset, value, ok):
        lines.append(f"| {text} | {tex} | {fset} | {value:.3f} | {'yes' if ok else 'no'} |")

    for tex in results:
        for fset in results[tex]:
            tri = measured(results, tex, fset, "trilinear", "rmse")
            fa = measured(results, tex, fset, "footprint_assembly", "rmse")
            r8, r16, r32 = (measured(results, tex, fset, f"ffm M={m}", "rmse") for m in (8, 16, 32))
            i16, i32 = (measured(results, tex, fset, f"ffm M={m} I", "rmse") for m in (16, 32))
            ex16 = measured(results, tex, fset, "ffm_exact M=16", "rmse")
            row("paper: M=8 sharper than trilinear (RMSE ratio < 1)", tex, fset, r8 / tri, r8 < tri)
            row("paper: M=16 better than trilinear", tex, fset, r16 / tri, r16 < tri)
            row("paper: M=32 equal to footprint assembly (ratio to FA <= 1.1)", tex, fset, r32 / fa, r32 <= 1.1 * fa)
            row("paper: integer snapping more accurate than mid-point (M=16, I / MS)", tex, fset, i16 / r16, i16 < r16)
            row("target: ffm M=16 <= 0.75x trilinear", tex, fset, r16 / tri, r16 <= 0.75 * tri)
            row("target: ffm M=16 I <= 0.75x trilinear", tex, fset, i16 / tri, i16 <= 0.75 * tri)
            row("target: ffm M=32 <= 0.55x trilinear", tex, fset, r32 / tri, r32 <= 0.55 * tri)
            row("target: ffm M=32 I <= 0.55x trilinear", tex, fset, i32 / tri, i32 <= 0.55 * tri)
            row("target: ffm_exact M=16 <= 0.35x trilinear", tex, fset, ex16 / tri, ex16 <= 0.35 * tri)
            t_ex = measured(results, tex, fset, "ffm_exact M=16", "time_ratio")
            row("target: ffm_exact M=16 cost <= 3x trilinear", tex, fset, t_ex, t_ex <= 3)
            t16 = measured(results, tex, fset, "ffm M=16", "time_ratio")
            row("target: ffm M=16 cost <= 1.5x trilinear", tex, fset, t16, t16 <= 1.5)
            ns = measured(results, tex, fset, "trilinear", "ns_1")
            row("target: trilinear >= 25 Mpixel/s on 1 thread (Mpx/s)", tex, fset, 1e3 / ns, 1e3 / ns >= 25)
            sp = measured(results, tex, fset, "trilinear", "thread_speedup")
            if (os.cpu_count() or 1) >= 2:
                row("target: 2 threads >= 1.8x one (trilinear speed-up)", tex, fset, sp, sp >= 1.8)
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per mode (median reported)")
    ap.add_argument("--footprints", type=int, default=20000, help="footprints per synthetic set")
    ap.add_argument("--order", choices=["round-robin", "per-mode"], default="round-robin",
                    help="round-robin: timed runs go over all modes in turn (cold caches); "
                    "per-mode: each mode's runs back to back (warm caches)")
    ap.add_argument("--json", help="also write the measurements here")
    args = ap.parse_args()

    print(f"# ffmip {ffmip.__version__}: filter modes, speed against error")
    print(f"\n{platform.processor() or platform.machine()}, {os.cpu_count()} hardware threads, Python {platform.python_version()}, numpy {np.__version__}; timed runs {args.order}")
    textures = {
        "checkerboard": synthetic.checkerboard(1024, 16),
        "value_noise": synthetic.value_noise(1024),
    }
    sets = synthetic.standard_sets(1024, n=args.footprints)
    results = {}
    for tname, tex in textures.items():
        mip = ffmip.MipMap(tex)
        results[tname] = {}
        for sname, quads in sets.items():
            rows, minified = measure(mip, quads, args.repeats, args.order)
            copy = copy_ns(quads, args.repeats)
            results[tname][sname] = {"rows": rows, "footprints": len(quads), "minified": minified, "copy_ns": copy}
            print_table(f"{tname} / {sname}", rows, len(quads), minified, copy)
    summary(results)
    claims(results)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
