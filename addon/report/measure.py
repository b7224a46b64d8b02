"""What the report measures, per scene and per mode (peers alike): error
against ``reference``, cost, texels and table memory.

Errors are over the scene's masked pixels (every footprint), and apart over
the minified ones (``ffmip.metrics.minified``: trilinear's level above 0)
and the rest ("magnified": magnified or one-to-one), in scene-linear colour
units, first three channels:

- ``rmse``; ``psnr`` = 10 log10(1 / MSE) dB (peak 1: the report's textures
  lie in [0, 1]), None where MSE is 0 (the reference itself);
- ``max_error``: the largest absolute channel difference;
- ``flip``: mean ꟻLIP (``flip-evaluator``, LDR, 67 pixels per degree) over
  the masked pixels, on images tone-mapped by clipping to [0, 1] and
  encoding with the sRGB transfer curve (OCIO's, ``ffmip.io``), the unmasked
  pixels black in both; image scenes only (None for synthetic sets);
- ``sharpness``: the high-frequency energy (mean squared discrete Laplacian
  of the luminance over pixels whose four neighbours are masked) over the
  reference's; below 1 is blurrier than the reference. Image scenes only.

Cost: median ns/pixel on one thread and on all (ffmip's modes: runs of all
modes interleaved, after one warm-up run each), texels fetched per pixel
(``FilterResult.texels``), and table memory: FFM's weight tables of the M
and snapping used, ``complete_weights`` entries of ``ffmip.table_sizes()``
times 1 byte (byte weights) or 4 (float), summed over the window shapes.
"""

from __future__ import annotations

import dataclasses
import math
import os
import statistics
import time

import numpy as np

from .. import api, metrics, tables
from .context import ModeResult, ModeSpec, ReportContext, Scene, Section

#: Timed runs of each mode per scene (after one warm-up run): full, quick.
FULL_REPEATS, QUICK_REPEATS = 3, 1
#: FLIP's observer: pixels per degree of visual angle (its default, a 0.7 m desktop view).
FLIP_PPD = 67.0
#: Rec. 709 luminance weights of linear RGB, for the sharpness measure.
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
#: Modes that read FFM's weight tables (ffm_adaptive's FFM paths do).
TABLE_MODES = ("ffm", "ffm_adaptive")


# ---- Errors -------------------------------------------------------------------------------


def _errors(colors: np.ndarray, reference: np.ndarray) -> dict:
    """rmse, psnr, max_error of (n, C) colours against the reference's."""
    if len(colors) == 0:
        return {"rmse": None, "psnr": None, "max_error": None, "pixels": 0}
    d = colors[:, :3].astype(np.float64) - reference[:, :3]
    mse = float(np.mean(d * d))
    return {"rmse": math.sqrt(mse), "psnr": 10 * math.log10(1 / mse) if mse > 0 else None,
            "max_error": float(np.abs(d).max()), "pixels": int(len(colors))}


def tone_map(image: np.ndarray) -> np.ndarray:
    """Scene-linear (H, W, 3) -> display sRGB in [0, 1]: clipped to [0, 1],
    then the sRGB transfer curve (OCIO's, through ``ffmip.io``)."""
    from ..io.colour import BUILTIN_SCENE_LINEAR, builtin_config

    clipped = np.clip(image[..., :3], 0.0, 1.0).astype(np.float32)
    return np.clip(builtin_config().convert(clipped, BUILTIN_SCENE_LINEAR, "sRGB"), 0.0, 1.0)


def flip_mean(ctx: ReportContext, scene: Scene, colors: np.ndarray, reference: np.ndarray) -> float:
    """Mean ꟻLIP of ``colors`` against ``reference`` (each (n, C)) over the
    scene's masked pixels (see the module's text for the tone map)."""
    import flip_evaluator

    def display(c):  # FLIP wants top row first; it does not change the error
        return np.ascontiguousarray(tone_map(ctx.image(scene, c[:, :3]))[::-1])

    error_map, _, _ = flip_evaluator.evaluate(display(reference), display(colors), "LDR", inputsRGB=True,
                                              applyMagma=False, computeMeanError=False,
                                              parameters={"ppd": FLIP_PPD})
    mask = np.zeros(scene.size[0] * scene.size[1], bool)
    mask[scene.pixels] = True
    return float(np.asarray(error_map).reshape(scene.size[0], scene.size[1], -1)[::-1][..., 0].reshape(-1)[mask].mean())


def high_frequency(ctx: ReportContext, scene: Scene, colors: np.ndarray) -> float:
    """Mean squared discrete Laplacian of the luminance over the pixels
    whose four neighbours are all masked (see the module's text)."""
    h, w = scene.size
    lum = ctx.image(scene, (colors[:, :3].astype(np.float64) @ LUMINANCE)[:, None])[..., 0]
    mask = np.zeros(h * w, bool)
    mask[scene.pixels] = True
    mask = mask.reshape(h, w)
    inner = mask[1:-1, 1:-1] & mask[:-2, 1:-1] & mask[2:, 1:-1] & mask[1:-1, :-2] & mask[1:-1, 2:]
    lap = 4 * lum[1:-1, 1:-1] - lum[:-2, 1:-1] - lum[2:, 1:-1] - lum[1:-1, :-2] - lum[1:-1, 2:]
    return float(np.mean(lap[inner] ** 2)) if inner.any() else math.nan


def is_image(scene: Scene) -> bool:
    """Whether the scene is a camera image (FLIP and sharpness apply) rather than a footprint set."""
    return scene.builder is not None


def table_bytes(result: ModeResult) -> int | None:
    """Bytes of the FFM weight tables ``result``'s mode reads (see the
    module's text); 0 for ffmip modes without tables, None for peers."""
    opt = result.spec.options
    if opt is None:
        return None
    if opt.mode not in TABLE_MODES:
        return 0
    per = 1 if opt.weights == "byte" else 4
    return sum(t["complete_weights"] * per for t in tables.table_sizes()
               if t["M"] == opt.M and t["snapping"] == opt.snapping)


# ---- Timing -------------------------------------------------------------------------------


def time_modes(ctx: ReportContext, scene: Scene) -> None:
    """Times every ffmip mode of ``ctx.modes`` on ``scene``, one thread and
    all threads, runs of all modes interleaved after one warm-up run each,
    and records the medians with :meth:`ReportContext.set_timing`."""
    repeats = QUICK_REPEATS if ctx.quick else FULL_REPEATS
    n = scene.pixel_count
    runs = {spec.label: ([], []) for spec in ctx.modes}
    variants = [(spec, k, dataclasses.replace(spec.options, threads=t))
                for spec in ctx.modes for k, t in ((0, 1), (1, 0))]
    for _, _, opt in variants:  # warm-up: tables loaded, pyramid built, pages touched
        api.filter(scene.mip, scene.quads, opt)
    for _ in range(repeats):
        for spec, k, opt in variants:
            t0 = time.perf_counter()
            api.filter(scene.mip, scene.quads, opt)
            runs[spec.label][k].append(time.perf_counter() - t0)
    for spec in ctx.modes:
        one, every = runs[spec.label]
        ctx.set_timing(scene, spec, statistics.median(one) * 1e9 / n, statistics.median(every) * 1e9 / n)


def cost_ns(scene: Scene, result: ModeResult) -> float | None:
    """ns/pixel on one thread; for a peer that only times whole frames,
    its seconds per frame over the scene's pixels (all threads)."""
    if result.ns_per_pixel_1 is not None:
        return result.ns_per_pixel_1
    if result.seconds_per_frame is not None:
        return result.seconds_per_frame * 1e9 / scene.pixel_count
    return None


# ---- The table of every measurement --------------------------------------------------------


def measure_scene(ctx: ReportContext, scene: Scene) -> dict:
    """{mode label: measurements} of ``scene``, ffmip's modes then the
    peers', the reference first (its errors 0, psnr None). Each entry:
    family, all / minified / magnified ({rmse, psnr, max_error, pixels}),
    flip, sharpness, ns_1, ns_all, cost_ns, seconds_per_frame,
    texels_per_pixel, table_bytes, notes."""
    ctx.progress(f"measuring {scene.key}: {scene.pixel_count} px, {len(ctx.modes)} modes")
    time_modes(ctx, scene)
    ref = ctx.reference(scene)
    minified = metrics.minified(scene.mip, scene.quads)
    image = is_image(scene)
    ref_hf = high_frequency(ctx, scene, ref.colors) if image else math.nan
    out = {}
    for r in [ref] + ctx.all_results(scene):
        c = r.colors
        entry = {
            "family": r.spec.family,
            "all": _errors(c, ref.colors),
            "minified": _errors(c[minified], ref.colors[minified]),
            "magnified": _errors(c[~minified], ref.colors[~minified]),
            "flip": flip_mean(ctx, scene, c, ref.colors) if image else None,
            "sharpness": (high_frequency(ctx, scene, c) / ref_hf) if image and ref_hf > 0 else None,
            "ns_1": r.ns_per_pixel_1,
            "ns_all": r.ns_per_pixel_all,
            "cost_ns": cost_ns(scene, r),
            "seconds_per_frame": r.seconds_per_frame,
            "texels_per_pixel": float(r.texels.mean()) if r.texels is not None else None,
            "table_bytes": table_bytes(r),
            "notes": r.notes,
        }
        out[r.spec.label] = entry
    return out


def measures(ctx: ReportContext) -> dict:
    """{scene key: :func:`measure_scene`}, measured once a run (kept in
    ``ctx.facts["measures"]``) and shared by every section."""
    if "measures" not in ctx.facts:
        ctx.facts["measures"] = {s.key: measure_scene(ctx, s) for s in ctx.scenes}
    return ctx.facts["measures"]


# ---- Modes --------------------------------------------------------------------------------


def modes(quick: bool) -> list[ModeSpec]:
    """The ffmip modes a run compares (the reference apart). Full: every mode,
    every M and snapping of ffm and ffm_exact, ffm_adaptive's presets.
    Quick: the baselines, ffm M = 8, 16, 32 (the paper's figures), one
    integer snapping, ffm_exact M = 16, ffm_adaptive's best preset."""
    from .. import options

    base = [ModeSpec.of(m) for m in ("trilinear", "footprint_assembly", "ewa")]
    if quick:
        return base + [ModeSpec.of("ffm", M=m) for m in (8, 16, 32)] + [
            ModeSpec.of("ffm", M=16, snapping="integer"), ModeSpec.of("ffm_exact", M=16),
            ModeSpec.of("ffm_adaptive", preset="best")]
    plain = [ModeSpec.of(m) for m in ("nearest", "bilinear", "supersample")]
    ffm = [ModeSpec.of(mode, M=m, snapping=s) for mode in ("ffm", "ffm_exact")
           for m in options.TABLE_M for s in options.SNAPPINGS]
    presets = next(f["choices"] for f in options.FIELDS if f["name"] == "preset")
    adaptive = [ModeSpec.of("ffm_adaptive", preset=p) for p in presets]
    return plain + base + ffm + adaptive


# ---- Sections -----------------------------------------------------------------------------


def _f(v, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, int):
        return str(v)
    return f"{v:.{digits}g}"


def section(ctx: ReportContext) -> Section:
    """Every measurement, one table per scene (the numbers in data/measurements.json)."""
    table = measures(ctx)
    bake = ctx.facts.get("bake_seconds", {})
    lines = ["Errors against `reference` in scene-linear units over the masked pixels (all), the minified ones "
             "(trilinear's level above 0) and the rest (magnified or one-to-one); PSNR with peak 1 (– for the "
             "reference itself); ꟻLIP is the mean over the masked pixels of images clipped to [0, 1] and sRGB "
             "encoded; sharpness is the high-frequency energy over the reference's. ns/px: medians on one thread "
             f"and on all ({_cpus()}); tables: FFM weight-table bytes of the M and snapping used.", ""]
    if bake:
        lines += [f"Bake s/frame: wall seconds of one frame of a one-mode `ffmip.blender.bake` on "
                  f"{ctx.facts.get('bake_scene')} (footprints, filtering, EXR + PNG + stats.json), texture read and "
                  "MIP build excluded.", ""]
    head = ("| mode | RMSE | RMSE min. | RMSE mag. | PSNR dB | max err | ꟻLIP | sharpness | ns/px 1 | ns/px all "
            "| texels/px | tables B |" + (" bake s/frame |" if bake else ""))
    for scene in ctx.scenes:
        lines += [f"### {scene.key}: {scene.title}", "",
                  f"{scene.size[1]}x{scene.size[0]} image, {scene.pixel_count} footprints, texture "
                  f"{scene.mip.shape[1]}x{scene.mip.shape[0]} ({scene.mip.wrap_u}).", "", head,
                  "|" + "---|" * (head.count("|") - 1)]
        for label, e in table[scene.key].items():
            row = [label, _f(e["all"]["rmse"]), _f(e["minified"]["rmse"]), _f(e["magnified"]["rmse"]),
                   _f(e["all"]["psnr"], 3), _f(e["all"]["max_error"], 3), _f(e["flip"]), _f(e["sharpness"], 3),
                   _f(e["ns_1"], 3), _f(e["ns_all"], 3), _f(e["texels_per_pixel"], 3), _f(e["table_bytes"])]
            if bake:
                row.append(_f(bake.get(label), 3))
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    return Section("Measurements", "\n".join(lines), {"measurements": table, "bake_seconds": bake,
                                                       "bake_scene": ctx.facts.get("bake_scene")})


def _cpus() -> str:
    return f"{os.cpu_count()} hardware threads here"


def summary(ctx: ReportContext, target_rows: list[dict]) -> Section:
    """The page's first table: per scene, trilinear's error, the most
    accurate and the fastest non-reference point, and the Pareto front; then
    the targets' count."""
    from . import speed_error

    table = measures(ctx)
    tri = ModeSpec.of("trilinear").label
    lines = ["| scene | footprints | trilinear RMSE | most accurate (RMSE, ns/px) | fastest (ns/px, RMSE) | Pareto front |",
             "|---|---|---|---|---|---|"]
    data = {}
    for scene in ctx.scenes:
        m = table[scene.key]
        pts = speed_error.scene_points(m)
        if not pts:
            continue
        best = min(pts, key=lambda k: pts[k][1])
        fast = min(pts, key=lambda k: pts[k][0])
        front = speed_error.pareto(pts)
        tri_rmse = m[tri]["all"]["rmse"] if tri in m else None
        data[scene.key] = {"pixels": scene.pixel_count, "trilinear_rmse": tri_rmse, "most_accurate": best,
                           "most_accurate_rmse": pts[best][1], "most_accurate_ns": pts[best][0], "fastest": fast,
                           "fastest_ns": pts[fast][0], "fastest_rmse": pts[fast][1], "pareto": front}
        lines.append(f"| {scene.key} | {scene.pixel_count} | {_f(tri_rmse)} | {best} ({_f(pts[best][1])}, "
                     f"{_f(pts[best][0], 3)}) | {fast} ({_f(pts[fast][0], 3)}, {_f(pts[fast][1])}) | "
                     f"{', '.join(front)} |")
    counts = {s: sum(r["status"] == s for r in target_rows) for s in ("met", "missed", "not measured")}
    lines += ["", f"Targets: {counts['met']} met, {counts['missed']} missed, {counts['not measured']} not measured "
              "(see *Targets and the paper's claims*)."]
    data["targets"] = counts
    return Section("Summary", "\n".join(lines), data)
