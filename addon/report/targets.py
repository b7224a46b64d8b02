"""The issue's four targets, the paper's three claims and ``targets.toml``'s
filter targets, each stated from this run: met, missed (by how much, with
what was measured about why) or not measured (and why not).

Measurable meanings:

- "better" / "sharper than": RMSE against the reference over the minified
  pixels below the other mode's (``targets.toml``'s ratio targets), and for
  "sharper" also a high-frequency energy ratio (``measure`` module's
  ``sharpness``) above the other mode's on the image scenes;
- "equal to": ``targets.toml``'s bound on the RMSE ratio (at most 1.1);
- "grazing views": the scenes in :data:`GRAZING`;
- "OIIO anisotropic": the OIIO peer's results whose label holds "aniso".

A target holds when it holds on every scene where it could be measured.
"""

from __future__ import annotations

import math
import os

from .. import metrics
from . import measure, speed_error
from .context import FFMIP, ModeSpec, ReportContext, Section

#: The grazing views: the paper's plane, the 1-degree plane and the synthetic grazing set.
GRAZING = ("checkerboard", "grazing_89", "synthetic:grazing_plane")
#: The peer family and label part that mark OpenImageIO's anisotropic lookups.
OIIO, ANISO = "oiio", "aniso"
#: At least this many times OIIO anisotropic's throughput at equal or lower RMSE.
OIIO_SPEEDUP = 10.0
#: The paper's three claims: ``targets.toml`` ids; the first also needs sharpness.
CLAIMS = ("paper_m8_sharper_than_trilinear", "paper_m16_better_than_trilinear", "paper_m32_equals_footprint_assembly")
SHARPER = "paper_m8_sharper_than_trilinear"
MET, MISSED, UNMEASURED = "met", "missed", "not measured"


def _row(id_, text, source, bound, status, value=None, scene=None, per_scene=None, how="", why="", close=""):
    """One target's verdict; ``close``: for a missed target of the issue, what
    would meet it, read off this run's measurements."""
    return {"id": id_, "text": text, "source": source, "bound": bound, "status": status, "value": value,
            "worst_scene": scene, "per_scene": per_scene or {}, "by_how_much": how, "why": why, "close": close}


def _ffmip_within(m: dict, pts: dict, rmse: float) -> dict:
    """The scene's ffmip points (label: (ns/pixel, RMSE)) at ``rmse`` or lower."""
    return {f: pts[f] for f in pts if m[f]["family"] == FFMIP and pts[f][1] <= rmse}


def _fastest_within(m: dict, pts: dict, rmse: float) -> str:
    """The fastest ffmip mode of a scene at ``rmse`` or lower, with its cost; or
    how far ffmip's most accurate mode is from it."""
    ok = _ffmip_within(m, pts, rmse)
    if ok:
        f = min(ok, key=lambda k: ok[k][0])
        return f"{f} ({ok[f][0]:.0f} ns/pixel, RMSE {ok[f][1]:.4g})"
    f = min((k for k in pts if m[k]["family"] == FFMIP), key=lambda k: pts[k][1])
    return f"none: the most accurate, {f}, needs {pts[f][1] / rmse:.2f}x lower error"


def _no_peer(ctx: ReportContext, family: str | None) -> str:
    reasons = {k: v for k, v in ctx.peer_unavailable.items() if family is None or k == family}
    if reasons:
        return "; ".join(f"{k}: {v}" for k, v in reasons.items())
    if not ctx.peers:
        return "no peer runs in this report (ffmip.report.peers.PEERS is empty)"
    return f"no {family or 'peer'} result on any scene" if family else "no peer result on any scene"


# ---- The targets ------------------------------------------------------------------


def pareto_is_ffmip(ctx: ReportContext, table: dict) -> dict:
    """No peer point on any scene's Pareto front."""
    text = "no peer mode is faster and more accurate than ffmip's: every Pareto front is ffmip's"
    per, offenders, closing, measured = {}, [], [], False
    for key, m in table.items():
        pts = speed_error.scene_points(m)
        peers = [k for k in pts if m[k]["family"] != FFMIP]
        if not peers:
            continue
        measured = True
        front = speed_error.pareto(pts)
        on = [k for k in front if m[k]["family"] != FFMIP]
        per[key] = len(on)
        for k in on:
            cost, err = pts[k]
            better = _ffmip_within(m, pts, err)
            if better:
                slowdown = min(c for c, _ in better.values()) / cost
                offenders.append(f"{k} on {key}: the fastest ffmip mode at its RMSE or lower is {slowdown:.2f}x slower")
                closing.append(f"on {key}, an ffmip mode at RMSE {err:.4g} {slowdown:.2f}x faster than today's")
            else:
                best = min(e for f, (_, e) in pts.items() if m[f]["family"] == FFMIP)
                offenders.append(f"{k} on {key}: RMSE {err:.4g}, below every ffmip mode's (best {best:.4g})")
                closing.append(f"on {key}, an ffmip mode with {best / err:.2f}x lower error than its best at under "
                               f"{cost:.0f} ns/pixel")
    if not measured:
        return _row("issue_pareto_ffmip", text, "issue", "0 peer points on a front", UNMEASURED,
                    why=_no_peer(ctx, None))
    n = sum(per.values())
    return _row("issue_pareto_ffmip", text, "issue", "0 peer points on a front", MET if n == 0 else MISSED, n,
                max(per, key=per.get) if n else None, per, f"{n} peer points on fronts" if n else "",
                "; ".join(offenders), "; ".join(dict.fromkeys(closing)))


def _oiio_aniso(m: dict) -> list[str]:
    return [k for k, v in m.items() if v["family"] == OIIO and ANISO in k and v["all"]["rmse"] is not None]


def oiio_throughput(ctx: ReportContext, table: dict) -> dict:
    """On each grazing view, for each OIIO anisotropic configuration, the
    fastest ffmip mode at its RMSE or lower, and how many times faster."""
    text = f"at least {OIIO_SPEEDUP:g}x OpenImageIO anisotropic's throughput at equal or lower RMSE on the grazing views"
    per, notes = {}, []
    for key, m in table.items():
        if not _grazing(key):
            continue
        pts = speed_error.scene_points(m)
        for o in _oiio_aniso(m):
            if o not in pts:
                continue
            cost, err = pts[o]
            ok = _ffmip_within(m, pts, err)
            if ok:
                f = min(ok, key=lambda k: ok[k][0])
                speedup = cost / ok[f][0]
                notes.append(f"{key} {o}: {f} {speedup:.1f}x faster")
            else:
                speedup = 0.0
                notes.append(f"{key} {o}: no ffmip mode at or below its RMSE {err:.4g}")
            per[f"{key} / {o}"] = speedup
    bound = f">= {OIIO_SPEEDUP:g}x"
    if not per:
        return _row("issue_oiio_10x", text, "issue", bound, UNMEASURED, why=_no_peer(ctx, OIIO))
    worst = min(per, key=per.get)
    v = per[worst]
    close = ""
    if v < OIIO_SPEEDUP:
        key, o = worst.split(" / ", 1)
        cost, err = speed_error.scene_points(table[key])[o]
        close = (f"on {key}, an ffmip mode at RMSE {err:.4g} or lower in {cost / OIIO_SPEEDUP:.0f} ns/pixel: "
                 + (f"{OIIO_SPEEDUP / v:.2f}x faster than the fastest today" if v > 0 else "none reaches that RMSE"))
    return _row("issue_oiio_10x", text, "issue", bound, MET if v >= OIIO_SPEEDUP else MISSED, v, worst, per,
                f"{v:.2f}x, {'above' if v >= OIIO_SPEEDUP else 'below'} {OIIO_SPEEDUP:g}x by "
                f"{abs(v / OIIO_SPEEDUP - 1) * 100:.0f} %", "; ".join(notes), close)


def _grazing(key: str) -> bool:
    return any(key == g or key.startswith(g + ":") or key.startswith(g + "@") for g in GRAZING)


def adaptive_vs_oiio(ctx: ReportContext, table: dict) -> list[dict]:
    """Each ffm_adaptive mode's RMSE over OIIO anisotropic's lowest, per grazing view."""
    adaptive = [s.label for s in ctx.modes if s.options.mode == "ffm_adaptive"]
    rows = []
    for label in adaptive:
        text = f"{label} at or below OpenImageIO anisotropic's RMSE on the grazing views"
        per = {}
        for key, m in table.items():
            aniso = _oiio_aniso(m)
            if not _grazing(key) or not aniso or label not in m:
                continue
            per[key] = m[label]["all"]["rmse"] / min(m[o]["all"]["rmse"] for o in aniso)
        if not per:
            rows.append(_row(f"issue_adaptive_vs_oiio:{label}", text, "issue", "<= 1", UNMEASURED,
                             why=_no_peer(ctx, OIIO)))
            continue
        worst = max(per, key=per.get)
        v = per[worst]
        m = table[worst]
        lowest = min(m[o]["all"]["rmse"] for o in _oiio_aniso(m))
        close = ("" if v <= 1 else f"on {worst}, RMSE {lowest:.4g} or lower; this run's fastest ffmip mode there: "
                 + _fastest_within(m, speed_error.scene_points(m), lowest))
        rows.append(_row(f"issue_adaptive_vs_oiio:{label}", text, "issue", "<= 1", MET if v <= 1 else MISSED, v,
                         worst, per, f"RMSE ratio {v:.3f} ({(v - 1) * 100:+.1f} %)", close=close))
    return rows


def flicker(ctx: ReportContext) -> list[dict]:
    """ffm_adaptive's temporal flicker at or below trilinear's (from
    ``ctx.facts["flicker"]``, {mode label: flicker}, which a temporal section
    records)."""
    values = ctx.facts.get("flicker")
    rows = []
    for spec in [s for s in ctx.modes if s.options.mode == "ffm_adaptive"]:
        text = f"temporal flicker of {spec.label} at or below trilinear's"
        tri = ModeSpec.of("trilinear").label
        if not values or spec.label not in values or tri not in values:
            rows.append(_row(f"issue_flicker:{spec.label}", text, "issue", "<= 1", UNMEASURED,
                             why="no temporal section in this run recorded flicker (ctx.facts['flicker'])"))
            continue
        v = metrics.ratio(values[spec.label], values[tri])
        steadier = [k for k, f in values.items() if k != tri and f <= values[tri]]
        close = ("" if v <= 1 else f"{(1 - 1 / v) * 100:.0f} % less flicker; at or below trilinear's in this run: "
                 + (", ".join(steadier) or "no other mode"))
        rows.append(_row(f"issue_flicker:{spec.label}", text, "issue", "<= 1", MET if v <= 1 else MISSED, v,
                         how=f"flicker ratio {v:.3f} ({(v - 1) * 100:+.1f} %)", close=close))
    return rows


# ---- targets.toml -------------------------------------------------------------------------


def _measure_of(ctx: ReportContext, scene, m: dict):
    """``Target.value``'s measure_of on one scene: RMSE over the minified
    pixels (computed for any config), timings (for timed modes only)."""

    def measure_of(config, what):
        spec = ModeSpec.of(**config)
        entry = m.get(spec.label)
        if what == "rmse":
            if entry is not None:
                v = entry["minified"]["rmse"]
                return math.nan if v is None else v
            mini = metrics.minified(scene.mip, scene.quads)
            return metrics.rmse(ctx.result(scene, spec).colors[mini], ctx.reference(scene).colors[mini])
        if entry is None or entry["ns_1"] is None:
            return math.nan
        return {"ns_1": entry["ns_1"], "mpx_per_s": 1000 / entry["ns_1"],
                "thread_speedup": entry["ns_1"] / entry["ns_all"]}[what]

    return measure_of


def toml_target(ctx: ReportContext, table: dict, target: metrics.Target) -> dict:
    """One ``targets.toml`` target measured on every scene."""
    bound = target.bound()
    if target.benchmark != "filter_modes" or target.revision:
        run = f"{target.benchmark}.py" + (f" --against {target.revision}" if target.revision else "")
        return _row(target.id, target.text, target.source, bound, UNMEASURED,
                    why=f"measured by benchmarks/{run}, not by the report")
    if (os.cpu_count() or 1) < target.min_cpus:
        return _row(target.id, target.text, target.source, bound, UNMEASURED,
                    why=f"needs {target.min_cpus} hardware threads, this machine has {os.cpu_count()}")
    per = {}
    for scene in ctx.scenes:
        v = target.value(_measure_of(ctx, scene, table[scene.key]))
        if not math.isnan(v):
            per[scene.key] = v
    if target.id == SHARPER:
        per_sharp = _sharper(table, target)
        failing = [k for k, ok in per_sharp.items() if not ok]
    else:
        per_sharp, failing = {}, []
    if not per:
        return _row(target.id, target.text, target.source, bound, UNMEASURED,
                    why="no scene measured it (no minified pixels, or the modes were not timed)")
    bad = [k for k, v in per.items() if not target.holds(v)]
    worst = max(per, key=lambda k: _closeness(target, per[k]))
    status = MET if not bad and not failing else MISSED
    how = f"{len(per) - len(bad)} of {len(per)} scenes hold; worst {per[worst]:.3f} on {worst} (bound {bound})"
    why = ""
    if per_sharp:
        how += f"; sharper (high-frequency energy) on {sum(per_sharp.values())} of {len(per_sharp)} image scenes"
    if bad or failing:
        failed = sorted(set(bad) | set(failing),  # the worst first; a scene failing sharpness alone last
                        key=lambda k: -_closeness(target, per[k]) if k in per else math.inf)
        why = _why(table, target, failed[:1])
        if len(failed) > 1:
            why += f"; also missed on {', '.join(failed[1:])}"
    return _row(target.id, target.text, target.source, bound, status, per[worst], worst, per, how, why)


def _closeness(target: metrics.Target, v: float) -> float:
    """How near ``v`` is to breaking the target's bounds (larger: nearer or beyond)."""
    edges = []
    if target.at_most is not None:
        edges.append(v - target.at_most)
    if target.below is not None:
        edges.append(v - target.below)
    if target.at_least is not None:
        edges.append(target.at_least - v)
    return max(edges)


def _sharper(table: dict, target: metrics.Target) -> dict[str, bool]:
    """Per image scene: the config's sharpness above the baseline's."""
    a, b = ModeSpec.of(**target.config).label, ModeSpec.of(**target.against).label
    return {k: m[a]["sharpness"] > m[b]["sharpness"] for k, m in table.items()
            if a in m and b in m and m[a]["sharpness"] is not None and m[b]["sharpness"] is not None}


def _why(table: dict, target: metrics.Target, scenes: list[str]) -> str:
    """What was measured on the scenes where ``target`` fails: both modes'
    RMSE on minified and magnified pixels, texels per pixel and sharpness."""
    a = ModeSpec.of(**target.config).label
    b = ModeSpec.of(**target.against).label if target.against else None
    parts = []
    for key in scenes:
        m = table[key]
        for label in [x for x in (a, b) if x in m]:
            e = m[label]
            mini, mag = e["minified"]["rmse"], e["magnified"]["rmse"]
            sharp = f", sharpness {e['sharpness']:.3f}" if e["sharpness"] is not None else ""
            parts.append(f"{key} {label}: RMSE minified {_fmt(mini)}, magnified {_fmt(mag)}, "
                         f"{_fmt(e['texels_per_pixel'])} texels/px{sharp}")
    return "; ".join(parts)


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.4g}"


# ---- The section --------------------------------------------------------------------------


def evaluate(ctx: ReportContext) -> list[dict]:
    """Every target's row (see :func:`_row`): the issue's four, the paper's
    three claims, then the rest of ``targets.toml``."""
    table = measure.measures(ctx)
    toml = {t.id: t for t in metrics.targets()}
    rows = [pareto_is_ffmip(ctx, table), oiio_throughput(ctx, table), *adaptive_vs_oiio(ctx, table), *flicker(ctx)]
    rows += [toml_target(ctx, table, toml[i]) for i in CLAIMS]
    rows += [toml_target(ctx, table, t) for i, t in toml.items() if i not in CLAIMS]
    return rows


def _value(v) -> str:
    return "" if v is None else f"{v:.3f}"


def section(ctx: ReportContext) -> Section:
    """The targets table: each target met, missed or not measured."""
    rows = evaluate(ctx)
    lines = ["Accuracy targets compare RMSE against `reference` over the minified pixels, as a ratio from this run; "
             "a target holds when it holds on every scene that measured it. \"Sharper\" also asks a higher "
             "high-frequency energy (mean squared Laplacian of the luminance) than the other mode's. Timing targets "
             "use this run's medians on this machine.", "",
             "| target | source | bound | value (worst scene) | status | by how much | measured where missed, or why not measured | what would meet it (from this run) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        where = f" ({r['worst_scene']})" if r["worst_scene"] else ""
        note, close = r["why"].replace("|", "/"), r["close"].replace("|", "/")
        lines.append(f"| {r['text']} | {r['source']} | {r['bound']} | {_value(r['value'])}{where} | "
                     f"**{r['status']}** | {r['by_how_much']} | {note} | {close} |")
    counts = {s: sum(r["status"] == s for r in rows) for s in (MET, MISSED, UNMEASURED)}
    lines += ["", f"{counts[MET]} met, {counts[MISSED]} missed, {counts[UNMEASURED]} not measured."]
    return Section("Targets and the paper's claims", "\n".join(lines), {"targets": rows, "counts": counts})
