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

--against REV compares two builds instead: this one and the build of commit
REV (benchmarks/revisions.py builds and installs it under .venvs/against once),
each in a worker process (filter_worker.py) on the same footprints, every
timed call on both builds, one after the other (which goes first alternates
from one repeat of a config to the next: an even --repeats balances it), in
the order above. It prints
per texture, set and mode both builds' ns/pixel, REV's time over this build's,
the times over trilinear's and, on sets of 64k footprints and up, two threads'
speed-up over one; then the targets of targets.toml that name REV. --isa
forces this build's kernels (FFMIP_ISA), with or without --against. With a
clean tree, --against HEAD times the installed build against itself: how far
its ratios stray from 1 is the noise of the machine and of the order.

    python benchmarks/filter_modes.py [--repeats 3] [--order per-mode] [--json out.json]
        [--footprints 20000] [--size 1024] [--plane 600] [--isa avx2]
        [--against 990891f [--configs trilinear,"ffm M=16"]]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# Before numpy loads: OpenBLAS's idle worker threads spin for a while after any
# BLAS call and would compete with the all-threads timings. Nothing here needs them.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import ffmip  # noqa: E402
import revisions  # noqa: E402  (this folder is on sys.path when a script here runs)
from ffmip import metrics, synthetic  # noqa: E402

HERE = Path(__file__).resolve().parent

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


def schedule(configs, repeats, order="round-robin", threads=(1, 0)):
    """The timed calls in the order they run, as (label, mode, options,
    threads) for each entry of ``configs`` ((label, mode, options) as in
    CONFIGS) and each thread count. Round-robin: the repeats go over all
    configs in turn, so a slow spell of the machine falls on every mode alike
    and the ratios stay fair. Per-mode: each config's repeats back to back,
    the thread counts alternating."""
    rounds = [configs] * repeats if order == "round-robin" else [[c] * repeats for c in configs]
    for configs_in_turn in rounds:
        for label, mode, kw in configs_in_turn:
            for t in threads:
                yield label, mode, kw, t


def timings(mip, quads, repeats, order="round-robin"):
    """Median seconds per (label, threads) of every config on one thread and
    on all threads (0), in :func:`schedule`'s order."""
    runs = {(label, threads): [] for label, _, _ in CONFIGS for threads in (1, 0)}
    for label, mode, kw, threads in schedule(CONFIGS, repeats, order):
        t0 = time.perf_counter()
        ffmip.filter(mip, quads, mode, threads=threads, **kw)
        runs[label, threads].append(time.perf_counter() - t0)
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


def names_revision(target, revision) -> bool:
    """Whether ``target`` belongs to a run against ``revision`` (a full sha;
    None: to a run of this build alone)."""
    if revision is None or target.revision is None:
        return revision is None and target.revision is None
    try:
        return revisions.resolve(target.revision) == revision
    except ValueError:  # a commit this clone lacks
        return False


def target_table(results, targets=None, revision=None) -> str:
    """Every filter_modes target of targets.toml against the measurements,
    per texture and set, as a markdown table: those of a run of this build
    alone, or with ``revision`` (a full sha) those of a run against it. A cell reads "-" where the
    target does not apply to the set and "n/a" where the run did not measure
    it (two threads on a small set)."""
    targets = [t for t in (metrics.targets() if targets is None else targets) if t.benchmark == "filter_modes"
               and names_revision(t, revision) and (os.cpu_count() or 1) >= t.min_cpus]
    lines = ["| claim or target | source | bound | " + " | ".join(
        f"{tex} {fset}" for tex in results for fset in results[tex]) + " |"]
    lines.append("|---|---|---|" + "---:|" * sum(len(results[tex]) for tex in results))
    for t in targets:
        cells = []
        for tex in results:
            for fset in results[tex]:
                rows = [row_of(results, tex, fset, spec) for spec in (t.config, t.against) if spec is not None]
                if t.sets is not None and fset not in t.sets:
                    cells.append("-")
                elif any(t.measure not in row for row in rows):
                    cells.append("n/a")
                else:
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


#: Footprints a set needs for --against to time it on two threads as well
#: (issue 16's target: "two threads ... on batches of 64k pixels and up").
LARGE_SET = 65536


def against_configs(targets=None):
    """The CONFIGS entries that the targets of --against runs name (as the
    config or its baseline), in CONFIGS order."""
    specs = [spec for t in (metrics.targets() if targets is None else targets) if t.revision is not None
             for spec in (t.config, t.against) if spec is not None]
    return [c for c in CONFIGS if {"mode": c[1], **c[2]} in specs]


class Worker:
    """A child process (filter_worker.py) that times ffmip.filter calls with
    the build its environment ``env`` imports, on the inputs in ``folder``.
    ``build`` is its description of that build (version, file, isa)."""

    def __init__(self, env, folder):
        self.proc = subprocess.Popen([sys.executable, str(HERE / "filter_worker.py"), str(folder)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
        self.build = self._answer()

    def _answer(self):
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"a timing worker ended (exit {self.proc.wait()}); its error is above")
        return json.loads(line)

    def seconds(self, **request) -> float:
        """Seconds of one ffmip.filter call (filter_worker.py's request)."""
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        return self._answer()["seconds"]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.proc.stdin.close()
        self.proc.wait()


def compare_builds(envs, textures, sets, configs, repeats, order, folder):
    """Times two builds on the same inputs, each in its own worker process.

    envs: {"old": environment, "new": environment} of the workers (the
        revision's build and this one's). textures: {name: (H, W, C)
        float32}; sets: {name: (N, 4, 2)}; both saved into ``folder`` as the
        workers' inputs. configs: (label, mode, options) entries of CONFIGS.
    Every call of :func:`schedule` runs on both builds, one after the other,
    so both see the same machine; which goes first alternates from one
    repeat of a config to the next. Sets of LARGE_SET footprints and up are
    timed on two threads too.

    Returns ({texture: {set: {"footprints": N, "rows": [...]}}}, {"old":
    build, "new": build}), a row per config with its medians in ns/pixel,
    ``revision_speedup`` (old ns_1 over new), ``time_ratio`` (to trilinear,
    where timed), ``two_thread_speedup`` (large sets; "_old" suffixed: the
    old build's) and every call's seconds.
    """
    folder = Path(folder)
    for name, texels in textures.items():
        np.save(folder / f"texture-{name}.npy", texels)
    for name, quads in sets.items():
        np.save(folder / f"set-{name}.npy", quads)
    with contextlib.ExitStack() as stack:
        workers = {b: stack.enter_context(Worker(env, folder)) for b, env in envs.items()}
        results = {}
        for tex in textures:
            results[tex] = {}
            for fset, quads in sets.items():
                threads = (1, 2) if len(quads) >= LARGE_SET and (os.cpu_count() or 1) >= 2 else (1,)
                # Warm-up: every table this batch needs, so no timing includes building it.
                for w in workers.values():
                    for _, mode, kw in configs:
                        w.seconds(texture=tex, set=fset, mode=mode, options=kw, threads=1, pixels=64)
                runs = {(b, label, t): [] for b in workers for label, _, _ in configs for t in threads}
                for label, mode, kw, t in schedule(configs, repeats, order, threads):
                    # The build that runs second runs faster (up to 1.2x when both are the same
                    # build): each config's calls take turns going first.
                    turn = list(workers) if len(runs["old", label, t]) % 2 == 0 else list(workers)[::-1]
                    for b in turn:
                        runs[b, label, t].append(
                            workers[b].seconds(texture=tex, set=fset, mode=mode, options=kw, threads=t))
                results[tex][fset] = {"footprints": len(quads), "rows": against_rows(runs, configs, len(quads))}
        return results, {b: w.build for b, w in workers.items()}


def against_rows(runs, configs, n):
    """compare_builds' rows from the seconds of every call, ``runs[build,
    label, threads]``, over n footprints."""
    med = {key: float(np.median(v)) for key, v in runs.items()}
    rows = []
    for label, mode, kw in configs:
        row = {"config": label, "mode": mode, "options": kw,
               "ns_1": med["new", label, 1] / n * 1e9, "ns_1_old": med["old", label, 1] / n * 1e9,
               "seconds": {f"{b} {t} thread{'s' * (t > 1)}": runs[b, lab, t] for b, lab, t in runs if lab == label}}
        row["revision_speedup"] = row["ns_1_old"] / row["ns_1"]
        if ("new", label, 2) in med:
            row["two_thread_speedup"] = med["new", label, 1] / med["new", label, 2]
            row["two_thread_speedup_old"] = med["old", label, 1] / med["old", label, 2]
        rows.append(row)
    base = next((r for r in rows if r["config"] == "trilinear"), None)
    for r in rows if base else ():
        r["time_ratio"] = metrics.ratio(r["ns_1"], base["ns_1"])
        r["time_ratio_old"] = metrics.ratio(r["ns_1_old"], base["ns_1_old"])
    return rows


def against_table(title, rows, pixels, old) -> str:
    """One texture and set of an --against run, as markdown."""
    out = [f"\n### {title}: {pixels:,} footprints\n",
           f"| mode | ns/px {old} | ns/px this build | {old} / this | time / trilinear {old} | this "
           f"| 2 threads speed-up {old} | this |",
           "|---|---:|---:|---:|---:|---:|---:|---:|"]
    cell = lambda r, key, fmt: format(r[key], fmt) if key in r else "-"  # noqa: E731
    for r in rows:
        out.append(f"| {r['config']} | {r['ns_1_old']:.1f} | {r['ns_1']:.1f} | {r['revision_speedup']:.2f}x "
                   f"| {cell(r, 'time_ratio_old', '.2f')} | {cell(r, 'time_ratio', '.2f')} "
                   f"| {cell(r, 'two_thread_speedup_old', '.2f')} | {cell(r, 'two_thread_speedup', '.2f')} |")
    return "\n".join(out)


def build_line(name, build) -> str:
    """A worker's build in one line."""
    isa = f", kernels {build['isa']}" if build["isa"] else ", no run-time ISA dispatch"
    return f"- {name}: ffmip {build['version']} from `{build['file']}`{isa}"


def run_against(args, textures, sets) -> int:
    """--against: this build beside revision args.against's; prints the
    comparison and writes args.json."""
    sha = revisions.resolve(args.against)
    old = sha[:9]
    envs = {"old": revisions.child_env(revisions.install(sha)), "new": revisions.child_env(isa=args.isa)}
    revisions.require_isa(envs["new"], args.isa)
    configs = against_configs()
    if args.configs:
        unknown = set(args.configs.split(",")) - {label for label, _, _ in CONFIGS}
        if unknown:
            sys.exit(f"--configs: no config is labelled {', '.join(sorted(unknown))}")
        configs = [c for c in CONFIGS if c[0] in args.configs.split(",")]
    with tempfile.TemporaryDirectory(prefix="ffmip-against-") as folder:
        results, builds = compare_builds(envs, textures, sets, configs, args.repeats, args.order, folder)
    print()
    print(build_line(old, builds["old"]))
    print(build_line("this build", builds["new"]))
    print(f"\nBoth builds in worker processes on the same footprints, each call on both in turn (the "
          f"first of the two alternating); medians of {args.repeats}, one thread; two threads too on sets "
          f"of {LARGE_SET:,} footprints and up.")
    print(f"\n### Targets against {old} (the speed-ups are {old}'s time over this build's)\n")
    timed = [{"mode": mode, **kw} for _, mode, kw in configs]
    targets = [t for t in metrics.targets() if all(spec in timed for spec in (t.config, t.against) if spec)]
    table = target_table(results, targets, revision=sha)
    print(table if table.count("\n") > 1 else f"No target of targets.toml names {old}.")
    for tex in results:
        for fset, entry in results[tex].items():
            print(against_table(f"{tex} / {fset}", entry["rows"], entry["footprints"], old))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"against": sha, "builds": builds, "results": results}, f, indent=1)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per mode (median reported)")
    ap.add_argument("--footprints", type=int, default=20000, help="footprints per random set")
    ap.add_argument("--size", type=int, default=1024, help="texture side in texels")
    ap.add_argument("--plane", type=int, default=600, help="grazing plane's side in pixels")
    ap.add_argument("--order", choices=["round-robin", "per-mode"], default="round-robin",
                    help="round-robin: timed runs go over all modes in turn (cold caches); "
                    "per-mode: each mode's runs back to back (warm caches)")
    ap.add_argument("--json", help="also write the measurements here")
    ap.add_argument("--against", metavar="REV",
                    help="time this build beside the build of commit REV (built and installed under .venvs/against "
                    "once), interleaved on the same footprints, against the targets that name REV")
    ap.add_argument("--isa", help="run this build under FFMIP_ISA=ISA (baseline, avx2, avx512)")
    ap.add_argument("--configs", help="with --against: the CONFIGS labels to time, comma-separated "
                    "(default: those its targets name)")
    args = ap.parse_args(argv)
    if args.isa and not args.against and os.environ.get("FFMIP_ISA") != args.isa:
        # FFMIP_ISA is read once, when ffmip is imported: this process imported it already.
        return subprocess.call([sys.executable, __file__, *(sys.argv[1:] if argv is None else argv)],
                               env={**os.environ, "FFMIP_ISA": args.isa})
    isa = getattr(ffmip, "isa", lambda: None)()
    if args.isa and not args.against and isa != args.isa:
        sys.exit(f"--isa {args.isa}: this build runs {isa or 'without run-time ISA dispatch (no ffmip.isa())'}")

    title = f"this build against {args.against}" if args.against else "speed against error"
    print(f"# ffmip {ffmip.__version__}: filter modes, {title}")
    print(f"\n{platform.processor() or platform.machine()}, {os.cpu_count()} hardware threads, Python {platform.python_version()}, numpy {np.__version__}; timed runs {args.order}")
    textures = {
        "checkerboard": synthetic.checkerboard(args.size, 16),
        "value_noise": synthetic.value_noise(args.size),
    }
    sets = footprint_sets(args.size, args.footprints, args.plane)
    if args.against:
        return run_against(args, textures, sets)
    if isa:
        print(f"\nKernels: {isa} (of {', '.join(ffmip.supported_isas())} on this CPU)")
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
