"""Cycles as a peer: the report's scenes rendered by Blender's path tracer,
so the page can say how many samples (and seconds) Cycles needs to reach
each ffmip mode's error.

What is rendered: the scene is rebuilt by its builder
(``ffmip.blender.scenes.BUILDERS``) at the Scene's frame, its texture written
to an EXR in a temporary folder and shown through the builders' own emission
material, and rendered on the CPU at 1, 4, 16, 64 and 256 samples per pixel
(quick: 1 and 4) with

- Image Texture interpolation **Closest**: each sample reads the level-0
  texel it lands in, so the mean over a pixel's samples converges to the
  integral of the piecewise-constant texture over the pixel, which is what
  ffmip's ``reference`` integrates. Linear (or Cubic, Smart) converges to
  the integral of the *interpolated* texture, a blurred one, and so to a
  higher floor.
- a 1 px box pixel filter (``pixel_filter_type='BOX'``, ``filter_width=1``):
  Cycles draws each sample's position from the filter, so a 1 px box is
  uniform over the pixel's square, the square whose corners make ffmip's
  footprint.
- no denoising, no adaptive sampling, view transform Standard (the EXR holds
  scene-linear values whatever the view transform; Standard is set so a
  viewer shows the same thing).
- the texture cache (``render.use_texture_cache``, Blender 5.x: tiles of an
  auto-generated .tx file, in the temporary folder) off, and on as a second
  series where the bpy version has one.

What remains between the converged render and the reference (the floor the
report measures, see :func:`screen_reference`): Cycles weighs the pixel's
square uniformly on the *screen*, the reference weighs its footprint
uniformly in *UV*; under perspective the pixel's far side covers more of the
texture than its near side, so on the screen each far texel weighs less than
each near one, and the two means differ wherever the texture varies inside a
pixel. Pixels on a silhouette or at the far clip are partly background in
Cycles; their footprints hold the surface alone.

Timings are whole renders (scene sync, BVH, image load, every pixel of the
frame, EXR write) after one untimed 1-sample warm-up render per series, which
also generates the texture cache's .tx file; ns/pixel divides them by the
Scene's masked pixels. One thread: ``render.threads = 1``; all: Blender's
automatic thread count.

bpy and OpenImageIO are imported inside the functions that need them.
Rendering empties the current Blender file (the builders start with
``read_factory_settings``); every file written lies in a temporary folder
that is removed afterwards.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ... import api
from ...metrics import rmse
from ..context import ModeResult, ModeSpec, ReportContext, Scene, Section
from . import PeerUnavailable, peer_name

FAMILY = "cycles"

#: Samples per pixel of the full report's sweep, and of --quick's.
SAMPLES = (1, 4, 16, 64, 256)
QUICK_SAMPLES = (1, 4)

#: The scenes Cycles renders: the paper's two ground planes and the grazing
#: view, where the targets compare peers. Each costs a sweep of five sample
#: counts, each render timed on all threads and on one, twice where the
#: texture cache exists: minutes a scene at 600x600 on two cores, so the rest
#: of the report's scenes are left to ffmip's modes and OpenImageIO.
SCENES = ("checkerboard", "map", "grazing_89")

#: The Image Texture node's interpolation in every render (see the module text).
INTERPOLATION = "Closest"

#: Sub-pixels per side of :func:`screen_reference` in the section: at most
#: SUPERSAMPLE, fewer where the sub-pixel image would pass SUPERSAMPLE_SIDE
#: pixels a side (its footprints take 64 bytes a sub-pixel), at least 2.
SUPERSAMPLE = 4
SUPERSAMPLE_SIDE = 1200


# ---- The modes --------------------------------------------------------------------------


def spec(samples: int, cache: bool) -> ModeSpec:
    """The ModeSpec of Cycles at ``samples`` per pixel, texture cache on or off."""
    return ModeSpec(f"cycles {samples} spp" + (" texture cache" if cache else ""), None, FAMILY)


def has_texture_cache() -> bool:
    """Whether this bpy's Cycles has a texture cache (``RenderSettings.use_texture_cache``:
    Blender 5.x has it, 4.5 has not)."""
    import bpy

    return "use_texture_cache" in bpy.types.RenderSettings.bl_rna.properties


def cache_series() -> tuple[bool, ...]:
    """The texture-cache settings to render: off, and on where this bpy has a cache."""
    return (False, True) if has_texture_cache() else (False,)


# ---- Rendering --------------------------------------------------------------------------


@dataclass(frozen=True)
class Render:
    """One render of a sweep.

    colors: float32 (n, C) at the Scene's pixels, in ``Scene.quads``' order,
        from the all-threads render.
    seconds_all, seconds_1: wall seconds of the whole render, all threads and
        one thread.
    identical: whether the one-thread render gave the same pixels (Cycles'
        samples do not depend on the thread count).
    tx_files: .tx files in the series' texture cache folder after the render
        (0 with the cache off; the cache is really on only where one was made).
    """

    samples: int
    cache: bool
    colors: np.ndarray
    seconds_all: float
    seconds_1: float
    identical: bool
    tx_files: int


def _require() -> None:
    """PeerUnavailable, saying what to install, unless bpy and OpenImageIO import."""
    for module, why in (("bpy", "Cycles needs the bpy module: pip install bpy"),
                        ("OpenImageIO", "reading Cycles' EXR needs OpenImageIO: pip install openimageio")):
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise PeerUnavailable(f"{why} ({e})") from e


def read_exr(path: str | Path) -> np.ndarray:
    """An EXR's pixels as float32 (H, W, C), row 0 at the **bottom**
    (Blender's render-buffer order; the file's first scanline is the top)."""
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(path))
    px = buf.get_pixels(oiio.FLOAT)
    if buf.has_error or px is None:
        raise OSError(f"cannot read {path}: {buf.geterror()}")
    return np.ascontiguousarray(np.asarray(px, np.float32).reshape(buf.spec().height, buf.spec().width, -1)[::-1])


def write_exr(path: str | Path, texels: np.ndarray) -> None:
    """Writes float32 (H, W, C) ``texels``, row 0 at the bottom, as a float EXR."""
    import OpenImageIO as oiio

    h, w, c = texels.shape
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), oiio.ImageSpec(w, h, c, oiio.FLOAT)):
        raise OSError(f"cannot write {path}: {oiio.geterror()}")
    try:
        if not out.write_image(np.ascontiguousarray(texels[::-1], np.float32)):
            raise OSError(f"cannot write {path}: {out.geterror()}")
    finally:
        out.close()


def build(scene: Scene):
    """Rebuilds ``scene`` in the current Blender file with its builder, at its
    frame, and returns the ``bpy.types.Scene``.

    Raises:
        PeerUnavailable: bpy or OpenImageIO missing.
        ValueError: the rebuilt view's render size is not ``scene.size``.
    """
    _require()
    from ...blender import scene_footprints, scenes

    bs = scenes.BUILDERS[scene.builder](**scene.builder_args)
    bs.frame_set(scene.frame)
    w, h = scene_footprints.render_size(bs)
    if (h, w) != tuple(scene.size):
        raise ValueError(f"scene {scene.key!r}: the rebuilt view renders {h}x{w}, the Scene's footprints are "
                         f"{scene.size[0]}x{scene.size[1]}")
    return bs


def _settings(bs, folder: Path, image) -> None:
    """The render settings of the module text; every Image Texture showing
    ``image`` reads a float EXR copy of it (a file, so the texture cache can
    tile it) with Closest interpolation."""
    import bpy

    from ...blender import images

    path = folder / "texture.exr"
    write_exr(path, images.image_texels(image))
    copy = bpy.data.images.load(str(path), check_existing=False)
    copy.colorspace_settings.name = "Linear Rec.709"  # the builders' texture space, Blender's scene linear
    for mat in bpy.data.materials:
        for node in (mat.node_tree.nodes if mat.node_tree else ()):
            if node.bl_idname == "ShaderNodeTexImage" and node.image == image:
                node.image = copy
                node.interpolation = INTERPOLATION
    c = bs.cycles
    c.device = "CPU"
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.use_denoising = False
    c.use_adaptive_sampling = False
    bs.view_settings.view_transform = "Standard"
    fmt = bs.render.image_settings
    fmt.file_format = "OPEN_EXR"
    fmt.color_depth = "32"
    fmt.color_mode = "RGBA"


def _set_cache(bs, cache: bool, folder: Path) -> None:
    if not has_texture_cache():
        if cache:
            raise ValueError("this bpy's Cycles has no texture cache (no RenderSettings.use_texture_cache)")
        return
    import bpy

    bs.render.use_texture_cache = cache
    bs.render.use_auto_generate_texture_cache = cache
    # A preference, not a scene setting: the builders' read_factory_settings
    # resets it, and render_sweep puts the old value back when it is done.
    bpy.context.preferences.filepaths.texture_cache_directory = str(folder)


def _render(bs, path: Path, *, threads: int) -> tuple[np.ndarray, float]:
    """Renders ``bs`` to the EXR ``path`` on ``threads`` threads (0: Blender's
    automatic count); returns its pixels (H, W, 4), row 0 at the bottom, and
    the wall seconds of the render."""
    import bpy

    r = bs.render
    r.threads_mode = "AUTO" if threads == 0 else "FIXED"
    if threads:
        r.threads = threads
    r.filepath = str(path)
    with _stdout_silenced():
        start = time.perf_counter()
        bpy.ops.render.render(write_still=True, scene=bs.name)
        seconds = time.perf_counter() - start
    return read_exr(path), seconds


@contextlib.contextmanager
def _stdout_silenced():
    """File descriptor 1 goes to the null device: Blender prints each render's
    progress there from C (some forty lines a render on 4.5), which would bury
    the report's own progress lines (on stderr, left alone). Errors still
    reach Python: a failed render raises from ``bpy.ops``."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def render_sweep(scene: Scene, samples: Sequence[int] = SAMPLES, caches: Sequence[bool] | None = None) -> list[Render]:
    """Renders ``scene`` with Cycles at each of ``samples`` per pixel, for
    each texture-cache setting in ``caches`` (default :func:`cache_series`),
    as the module text describes: one :class:`Render` each, caches outer,
    samples inner.

    Raises:
        PeerUnavailable: bpy or OpenImageIO missing.
        ValueError: ``scene`` has no builder (a synthetic set), or the
            rebuilt view's size differs from the Scene's.
    """
    if scene.builder is None:
        raise ValueError(f"scene {scene.key!r} has no builder: Cycles renders scenes, not footprint sets")
    _require()
    import bpy

    caches = cache_series() if caches is None else tuple(caches)
    prefs = bpy.context.preferences.filepaths
    old_cache_folder = getattr(prefs, "texture_cache_directory", None)
    out = []
    try:
        with tempfile.TemporaryDirectory(prefix="ffmip-cycles-") as tmp:
            folder = Path(tmp)
            bs = build(scene)
            _settings(bs, folder, bpy.data.images[scene.image_name])
            c = scene.mip.channels
            for cache in caches:
                tx_folder = folder / f"tx-{'on' if cache else 'off'}"  # each series its own
                _set_cache(bs, cache, tx_folder)
                bs.cycles.samples = 1
                _render(bs, folder / "warm-up.exr", threads=0)
                for spp in samples:
                    bs.cycles.samples = spp
                    img, seconds_all = _render(bs, folder / "all.exr", threads=0)
                    img_1, seconds_1 = _render(bs, folder / "one.exr", threads=1)
                    colors = img.reshape(-1, img.shape[2])[scene.pixels, :c]
                    tx = len(list(tx_folder.glob("**/*.tx")))
                    out.append(Render(spp, cache, colors, seconds_all, seconds_1, bool(np.array_equal(img, img_1)), tx))
    finally:
        if old_cache_folder is not None:
            prefs.texture_cache_directory = old_cache_folder
    return out


def results(ctx: ReportContext, scene: Scene) -> list[ModeResult]:
    """Cycles' results on ``scene``: one ModeResult per samples count and
    texture-cache setting (:data:`SAMPLES`, :data:`QUICK_SAMPLES` with
    ``ctx.quick``); none for a scene outside :data:`SCENES` or a synthetic
    footprint set, which has no scene to render.

    Raises:
        PeerUnavailable: bpy or OpenImageIO missing.
    """
    if scene.builder not in SCENES:
        return []
    _require()
    import bpy

    samples = QUICK_SAMPLES if ctx.quick else SAMPLES
    ctx.progress(f"cycles: rendering {scene.key} at {', '.join(map(str, samples))} spp")
    n = scene.pixel_count
    found = []
    for r in render_sweep(scene, samples):
        cache = (f"texture cache on ({r.tx_files} .tx file made by the warm-up render)" if r.cache else
                 "texture cache off" if has_texture_cache() else "no texture cache in this bpy")
        notes = (f"Cycles {bpy.app.version_string} CPU, {r.samples} spp, Image Texture {INTERPOLATION}, 1 px box "
                 f"filter, no denoising or adaptive sampling, {cache}; times are whole renders (sync, BVH, image "
                 f"load, all {scene.size[0]}x{scene.size[1]} pixels, EXR write) over the {n} masked pixels")
        if not r.identical:
            notes += "; the one-thread render's pixels differed from the all-threads one's"
        found.append(ModeResult(spec(r.samples, r.cache), r.colors, ns_per_pixel_1=r.seconds_1 / n * 1e9,
                                ns_per_pixel_all=r.seconds_all / n * 1e9, seconds_per_frame=r.seconds_all,
                                notes=notes))
    return found


# ---- Samples to match a mode ------------------------------------------------------------


@dataclass(frozen=True)
class SweepPoint:
    """One render of a sweep: samples per pixel, its RMSE against the
    reference, its wall seconds per frame."""

    samples: int
    rmse: float
    seconds: float


@dataclass(frozen=True)
class Match:
    """What Cycles needs to reach an error.

    samples, seconds: interpolated log-log between the two renders whose RMSE
        brackets the target; None when no render of the sweep reached it.
    reached: "interpolated"; "at 1 spp" (1 sample is already at or below the
        target, so samples is 1: Cycles cannot take fewer; "at fewest spp"
        for a sweep that starts above 1); or "not reached" (even the most
        samples stayed above it). The section turns "not reached" into
        "below the floor" where the target is under the sweep's floor.
    """

    samples: float | None
    seconds: float | None
    reached: str


def spp_to_match(points: Sequence[SweepPoint], target_rmse: float) -> Match:
    """The samples per pixel and seconds per frame Cycles needs for an RMSE of
    ``target_rmse``: at the first render of the sweep (in order of samples)
    at or below it, interpolated log-log (log samples, log seconds linear in
    log RMSE) from the render before it.

    Raises:
        ValueError: no points, or a target that is not a positive finite number.
    """
    if not points:
        raise ValueError("spp_to_match: no sweep points")
    if not (math.isfinite(target_rmse) and target_rmse > 0):
        raise ValueError(f"spp_to_match: target_rmse must be a positive finite RMSE, got {target_rmse}")
    pts = sorted(points, key=lambda p: p.samples)
    if pts[0].rmse <= target_rmse:
        return Match(pts[0].samples, pts[0].seconds, "at 1 spp" if pts[0].samples == 1 else "at fewest spp")
    for a, b in zip(pts, pts[1:]):
        if b.rmse <= target_rmse:
            if b.rmse <= 0 or b.rmse == a.rmse:
                return Match(b.samples, b.seconds, "interpolated")
            t = (math.log(target_rmse) - math.log(a.rmse)) / (math.log(b.rmse) - math.log(a.rmse))
            lerp = lambda x, y: math.exp(math.log(x) + t * (math.log(y) - math.log(x)))  # noqa: E731
            return Match(lerp(a.samples, b.samples), lerp(a.seconds, b.seconds), "interpolated")
    return Match(None, None, "not reached")


# ---- The floor --------------------------------------------------------------------------


def supersample(scene: Scene) -> int:
    """The sub-pixels per side the section's floor uses on ``scene``."""
    return max(2, min(SUPERSAMPLE, SUPERSAMPLE_SIDE // max(scene.size)))


def screen_reference(scene: Scene, k: int = SUPERSAMPLE) -> np.ndarray:
    """What Cycles converges to, from ffmip: the mean over each pixel's k x k
    sub-pixels of ffmip's reference on the sub-pixels' footprints (the same
    view rendered at k times the size), so that the pixel is weighed
    uniformly on the screen, as Cycles' box filter weighs it, up to the
    perspective within a sub-pixel. float32 (n, C) in ``scene.quads``' order;
    a sub-pixel that sees no surface counts as 0 (background).

    Raises:
        PeerUnavailable, ValueError: as :func:`build`.
    """
    from ...blender import scene_footprints

    bs = build(scene)
    bs.render.resolution_x *= k
    bs.render.resolution_y *= k
    fp = scene_footprints.footprints(bs, image=scene.image_name)
    sub = np.zeros(fp.mask.shape + (scene.mip.channels,), np.float64)
    sub[fp.mask] = api.filter(scene.mip, fp.quads[fp.mask], "reference").colors
    h, w = scene.size
    if fp.mask.shape != (h * k, w * k):
        raise ValueError(f"scene {scene.key!r}: {k}x the render size gave {fp.mask.shape}, not {(h * k, w * k)}")
    mean = sub.reshape(h, k, w, k, -1).mean(axis=(1, 3))
    return mean.reshape(h * w, -1)[scene.pixels].astype(np.float32)


# ---- The page ---------------------------------------------------------------------------


def sweep(ctx: ReportContext, scene: Scene, cache: bool) -> list[SweepPoint]:
    """Cycles' renders of ``scene`` with texture cache ``cache`` as
    SweepPoints (RMSE against ``ctx.reference``), in order of samples; empty
    when Cycles gave none."""
    ref = ctx.reference(scene).colors
    by_label = {r.spec.label: r for r in ctx.peer_results(scene) if r.spec.family == FAMILY}
    out = []
    for spp in SAMPLES:
        r = by_label.get(spec(spp, cache).label)
        if r is not None:
            out.append(SweepPoint(spp, rmse(r.colors, ref), r.seconds_per_frame))
    return out


def _fmt(x: float | None) -> str:
    return "—" if x is None else f"{x:.3g}"


_SERIES = {False: "cache off", True: "cache on"}


def _sweep_table(series: dict[bool, list[SweepPoint]], floor: float) -> str:
    """Markdown: one row per samples count, RMSE and seconds per series; the floor last."""
    head = "| spp | " + " | ".join(f"RMSE {_SERIES[c]} | s/frame {_SERIES[c]}" for c in series) + " |"
    rows = [head, "|---:|" + "---:|---:|" * len(series)]
    by_spp = {c: {p.samples: p for p in pts} for c, pts in series.items()}
    for spp in sorted({p.samples for pts in series.values() for p in pts}):
        cells = []
        for c in series:
            p = by_spp[c].get(spp)
            cells += [_fmt(p.rmse), _fmt(p.seconds)] if p else ["—", "—"]
        rows.append(f"| {spp} | " + " | ".join(cells) + " |")
    rows.append(f"| floor | {floor:.3g} |" + " |" * (2 * len(series) - 1))
    return "\n".join(rows)


def convergence_slope(points: Sequence[SweepPoint], floor: float) -> float | None:
    """The least-squares slope of log RMSE against log samples over the
    points whose RMSE is above twice ``floor`` (where noise, not the floor,
    makes the error): -0.5 for plain Monte Carlo, steeper for stratified
    samples. None with fewer than two such points."""
    pts = [p for p in points if p.rmse > 2 * floor]
    if len({p.samples for p in pts}) < 2:
        return None
    x = np.log([p.samples for p in pts])
    y = np.log([p.rmse for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def _match_table(ctx: ReportContext, scene: Scene, series: dict[bool, list[SweepPoint]],
                 floor: float) -> tuple[str, list[dict]]:
    """Markdown: one row per ffmip mode, its RMSE and the spp and seconds each
    series needs to match it; and the same as JSON-able rows. A mode the
    sweep did not reach whose RMSE is at or below the floor is marked "below
    the floor": more samples would not reach it either."""
    ref = ctx.reference(scene).colors
    head = ("| mode | RMSE | ffmip s/frame | " + " | ".join(f"spp {_SERIES[c]} | s {_SERIES[c]}" for c in series)
            + " |")
    rows, data = [head, "|---|---:|---:|" + "---:|---:|" * len(series)], []
    for mode in ctx.modes:
        r = ctx.result(scene, mode)
        e = rmse(r.colors, ref)
        own = None if r.ns_per_pixel_all is None else r.ns_per_pixel_all * scene.pixel_count * 1e-9
        cells = [_fmt(own)]
        for c, pts in series.items():
            m = spp_to_match(pts, e) if e > 0 else Match(None, None, "not reached")
            if m.samples is None and e <= floor:
                m = Match(None, None, "below the floor")
                cells += ["never (floor)", "—"]
            elif m.samples is None:
                cells += [f"> {pts[-1].samples}", "—"]
            else:
                cells += [("≤ " if m.reached != "interpolated" else "") + _fmt(m.samples), _fmt(m.seconds)]
            data.append({"mode": mode.label, "rmse": e, "ffmip_seconds": own, "texture_cache": c,
                         "samples": m.samples, "seconds": m.seconds, "reached": m.reached})
        rows.append(f"| {mode.label} | {e:.3g} | " + " | ".join(cells) + " |")
    return "\n".join(rows), data


def section(ctx: ReportContext) -> Section:
    """The Cycles section: per scene, its sweep (RMSE and seconds per frame at
    each samples count, texture cache off and on), the floor (the screen-space
    mean of :func:`screen_reference` against the reference), and for each of
    ffmip's modes its RMSE and the samples and seconds Cycles needs to match it
    (:func:`spp_to_match`)."""
    blocks = [
        f"Cycles renders the scenes {', '.join(SCENES)} (where the report has them) with an emission shader (Image Texture **{INTERPOLATION}**, 1 px box pixel "
        "filter, no denoising or adaptive sampling, CPU); its error is measured against the same reference as "
        "ffmip's modes. Closest makes the samples' mean converge to the box integral of the texture over the "
        "pixel, as the reference does; what remains at many samples is the pixel weighed uniformly on the screen "
        "rather than in UV (perspective within a pixel) and partly covered pixels on silhouettes. *Floor* is that "
        "limit measured: ffmip's reference on k×k sub-pixels, averaged, against the reference (k per scene below). "
        "Seconds are whole renders of the frame (sync, BVH, image load, every pixel, EXR write) on all cores; the "
        "samples and seconds to match a mode are interpolated log–log between the two renders around its RMSE "
        "(≤: one sample already does; >: not reached by the most samples; never: the mode's RMSE is below the "
        "floor)."]
    data = {"interpolation": INTERPOLATION, "scenes": {}}
    for scene in ctx.scenes:
        series = {c: pts for c in (False, True) if scene.builder is not None and (pts := sweep(ctx, scene, c))}
        if not series:
            continue
        k = supersample(scene)
        ctx.progress(f"cycles: floor of {scene.key} ({k}x{k} sub-pixels)")
        floor = rmse(screen_reference(scene, k), ctx.reference(scene).colors)
        table, matches = _match_table(ctx, scene, series, floor)
        slopes = {c: convergence_slope(pts, floor) for c, pts in series.items()}
        rate = "; ".join(f"{_SERIES[c]} RMSE ∝ spp^{v:.2f}" for c, v in slopes.items() if v is not None)
        blocks.append(f"### {scene.key}: {scene.title}\n\nFloor from {k}×{k} sub-pixels. "
                      + (f"Where the RMSE is above twice the floor, {rate}. " if rate else "")
                      + f"ffmip s/frame: the mode's filtering alone, all threads.\n\n"
                      f"{_sweep_table(series, floor)}\n\n{table}")
        data["scenes"][scene.key] = {
            "floor_rmse": floor, "supersample": k, "slope": {_SERIES[c]: v for c, v in slopes.items()},
            "sweep": {_SERIES[c]: [dict(samples=p.samples, rmse=p.rmse, seconds=p.seconds) for p in pts]
                      for c, pts in series.items()},
            "matches": matches,
        }
    if not data["scenes"]:
        if FAMILY in ctx.peer_unavailable:
            why = ctx.peer_unavailable[FAMILY]
        elif FAMILY not in {peer_name(p) for p in ctx.peers}:
            why = "this run was asked for no peers (--no-peers)"
        else:
            why = "no scene has a builder (synthetic footprint sets only)"
        blocks.append(f"Cycles did not run: {why}.")
    return Section("Cycles: samples to match each mode", "\n\n".join(blocks), data)
