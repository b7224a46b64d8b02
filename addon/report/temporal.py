"""The paper's figures 19-21: temporal coherence. The checkerboard seen
diagonally (the checkerboard scene with the camera yawed by
:data:`YAW_DEG`), rendered before and after an epsilon move of the camera,
and the histogram of the difference image per mode, its counts on a log
scale; the paper (section 3) finds no peaks "in the right area of the
histogram" (large changes, aliasing) for FFM, and about the same extent of
non-zero values as trilinear.

The move is sideways, by the distance that shifts the ground point at the
image centre by :data:`SHIFT_PX` pixels. The same is measured over the
consecutive frames of the ``camera_animation`` scene.

One number per mode, its flicker: how far its change between the two
images departs from the reference's own change, RMS(mode's difference -
reference's difference) / RMS(reference's difference), over the colour
channels of the pixels both images cover (0: it changes exactly as the
exact box filter does). Beside it, the extent, the 99.9th percentile of
|luminance difference|, and the share of pixels whose luminance changes by
more than :data:`TAIL`; for ffm_adaptive, how much of its squared change
error comes from the pixels it sends to FFM rather than trilinear.

The views need bpy (``ffmip.blender.scenes`` and
``ffmip.blender.scene_footprints``); the measures take any :class:`Pair`.
"""

from __future__ import annotations

import itertools
import math
import weakref
from dataclasses import dataclass

import numpy as np

from .. import metrics, synthetic
from .context import REFERENCE, ReportContext, Scene, Section
from .plotting import ADAPTIVE, COLOURS, PAPER_MODES, fmt, link, luminance, pyplot, save, scene_of

#: The diagonal view: the checkerboard camera turned this far about the vertical.
YAW_DEG = 45.0
#: The epsilon move: the image centre's ground point moves this many pixels.
SHIFT_PX = 0.5
#: Frames of camera_animation whose consecutive pairs are measured.
FRAMES_QUICK, FRAMES_FULL = range(1, 4), range(1, 5)
#: A luminance change above this is in the histogram's "right area".
TAIL = 0.25
#: Histogram bins of |luminance difference| over [0, 1].
BINS = 50
#: Extents within this fraction of trilinear's count as "about the same".
SAME = 0.25


@dataclass
class Pair:
    """Two views of one scene a small step apart: ``before`` and ``after``
    (each a :class:`Scene` with its own footprints, the same texture)."""

    before: Scene
    after: Scene

    def shared(self) -> tuple[np.ndarray, np.ndarray]:
        """Indices into before's and after's pixels (k,) of the pixels both cover."""
        if self.before.size != self.after.size:
            raise ValueError(f"pair {self.before.key!r} -> {self.after.key!r}: image sizes differ")
        _, ib, ia = np.intersect1d(self.before.pixels, self.after.pixels, assume_unique=True, return_indices=True)
        return ib, ia


def difference(ctx: ReportContext, pair: Pair, spec) -> np.ndarray:
    """``spec``'s change between the two views on the shared pixels:
    after - before, float64 (k, 3) scene-linear colour (the first 3 channels)."""
    ib, ia = pair.shared()
    a = ctx.result(pair.after, spec).colors[ia, :3].astype(np.float64)
    return a - ctx.result(pair.before, spec).colors[ib, :3]


def modes(ctx: ReportContext) -> list:
    """The modes measured: the paper's, its policy (ffm_adaptive's defaults),
    then every other ffm_adaptive of the report's modes (the flicker target
    reads each)."""
    adaptive = [s for s in ctx.modes if s.options is not None and s.options.mode == "ffm_adaptive" and s != ADAPTIVE]
    return [*PAPER_MODES, ADAPTIVE, *adaptive]


def measure(ctx: ReportContext, pairs: list[Pair]) -> dict:
    """Per mode of :func:`modes` (and the reference): flicker (pooled over
    the pairs), extent, tail share, and the histogram of |luminance
    difference| (counts per bin of ``bin_edges``)."""
    edges = np.linspace(0.0, 1.0, BINS + 1)
    out = {"pairs": [[p.before.key, p.after.key] for p in pairs], "bin_edges": edges.tolist(), "modes": {}}
    ref = [difference(ctx, p, REFERENCE) for p in pairs]
    ref_energy = sum(float((d * d).sum()) for d in ref)
    for spec in (REFERENCE, *modes(ctx)):
        diffs = ref if spec is REFERENCE else [difference(ctx, p, spec) for p in pairs]
        dl = np.abs(np.concatenate([luminance(d) for d in diffs]))
        err = sum(float(((d - r) ** 2).sum()) for d, r in zip(diffs, ref))
        out["modes"][spec.label] = {
            "flicker": math.sqrt(err / ref_energy) if ref_energy > 0 else math.nan,
            "extent": float(np.percentile(dl, 99.9)) if len(dl) else math.nan,
            "tail": float((dl > TAIL).mean()) if len(dl) else math.nan,
            "pixels": int(len(dl)),
            "histogram": np.histogram(np.minimum(dl, 1.0), edges)[0].tolist(),
        }
        if spec.options is not None and spec.options.mode == "ffm_adaptive":
            out["modes"][spec.label]["by_path"] = _by_path(ctx, pairs, spec, diffs, ref)
    return out


def _by_path(ctx, pairs, spec, diffs, ref) -> dict:
    """Where an adaptive mode's flicker comes from: the share of the shared
    pixels per path group (the path of the view before the move) and the
    share of the squared change error (flicker's numerator) they carry."""
    paths = np.concatenate([ctx.result(p.before, spec).path[p.shared()[0]] for p in pairs])
    error = np.concatenate([((d - r) ** 2).sum(axis=1) for d, r in zip(diffs, ref)])
    return {"pixels": metrics.path_distribution(paths), "flicker_energy": metrics.path_distribution(paths, error)}


# ---- The views (bpy) ------------------------------------------------------------------


def _view(bpy_scene, *, name: str, key: str, title: str, mip, builder: str, builder_args: dict) -> Scene:
    from ..blender.scene_footprints import footprints
    from ..blender.scenes import IMAGES

    fp = footprints(bpy_scene, image=IMAGES[builder])
    return Scene(name, title, fp.shape, fp.quads[fp.mask], np.flatnonzero(fp.mask.ravel()).astype(np.int64), mip,
                 builder, dict(builder_args), IMAGES[builder], int(bpy_scene.frame_current), key)


def sideways_step(width: int, shift_px: float = SHIFT_PX) -> float:
    """World units the camera moves sideways so that the checkerboard view's
    image-centre ground point shifts ``shift_px`` pixels (a width-pixel
    image): the point's distance times the pixel's angle."""
    from ..blender.scenes import CHECKER_VIEW as v

    distance = v["camera_height"] / math.sin(math.radians(v["pitch_deg"]))
    return shift_px * distance * math.radians(v["fov_deg"]) / width


def diagonal_pair(size: int, texture: int, mip) -> Pair:
    """The diagonal checkerboard view before and after the epsilon move."""
    from ..blender import scenes

    args = {"size": size, "texture": texture}
    bpy_scene = scenes.checkerboard(**args)
    cam = bpy_scene.camera
    cam.rotation_euler.z = math.radians(YAW_DEG)
    title = f"checkerboard seen diagonally (yaw {YAW_DEG:g} degrees)"
    before = _view(bpy_scene, name="checkerboard_diagonal", key="temporal:diagonal", title=title, mip=mip,
                   builder="checkerboard", builder_args=args)
    step = sideways_step(size)
    yaw = math.radians(YAW_DEG)
    cam.location.x += step * math.cos(yaw)
    cam.location.y += step * math.sin(yaw)
    after = _view(bpy_scene, name="checkerboard_diagonal", key="temporal:diagonal+move",
                  title=f"{title}, moved {SHIFT_PX:g} pixel sideways", mip=mip, builder="checkerboard",
                  builder_args=args)
    return Pair(before, after)


def animation_pairs(size: int, texture: int, mip, frames: range) -> list[Pair]:
    """camera_animation's consecutive frames of ``frames``."""
    from ..blender import scenes

    args = {"size": size, "texture": texture}
    bpy_scene = scenes.camera_animation(**args)
    views = []
    for f in frames:
        bpy_scene.frame_set(f)
        views.append(_view(bpy_scene, name="camera_animation", key=f"temporal:camera_animation@{f}",
                           title=f"camera_animation, frame {f}", mip=mip, builder="camera_animation",
                           builder_args=args))
    return [Pair(a, b) for a, b in zip(views, views[1:])]


_VIEWS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def views(ctx: ReportContext) -> dict[str, list[Pair]]:
    """The diagonal pair and the animation's pairs for this report, built once
    per context: at the size and texture of the report's checkerboard scene
    (96 or 600 pixels, 1024 texels without one)."""
    if ctx not in _VIEWS:
        board = scene_of(ctx, "checkerboard")
        size = board.size[1] if board is not None else (96 if ctx.quick else 600)
        texture = board.builder_args.get("texture", 1024) if board is not None else 1024
        if board is not None and board.mip.shape[0] == texture:
            mip = board.mip
        else:
            from .. import api

            mip = api.MipMap(synthetic.checkerboard(texture, 16))
        ctx.progress(f"temporal: views at {size}x{size}")
        _VIEWS[ctx] = {
            "diagonal": [diagonal_pair(size, texture, mip)],
            "animation": animation_pairs(size, texture, mip, FRAMES_QUICK if ctx.quick else FRAMES_FULL),
        }
    return _VIEWS[ctx]


# ---- Figures and the page -------------------------------------------------------------


def _histogram_figure(ctx, d, name, title):
    plt = pyplot()
    labels = [label for label in d["modes"] if label != REFERENCE.label]
    cols = 3
    rows = -(-len(labels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(8.4, 2.3 * rows), sharex=True, sharey=True, layout="constrained")
    edges = np.asarray(d["bin_edges"])
    ref = d["modes"][REFERENCE.label]["histogram"]
    for ax, label, colour in zip(axes.ravel(), labels, itertools.cycle(COLOURS)):
        ax.stairs(ref, edges, color="#999999", lw=1.0, label="reference")
        ax.stairs(d["modes"][label]["histogram"], edges, color=colour, lw=1.2, label=label)
        ax.axvline(TAIL, color="#000000", lw=0.5, ls=":")
        ax.set_yscale("log")
        ax.set_title(f"{label}: flicker {fmt(d['modes'][label]['flicker'])}", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(labels):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("|luminance difference| (linear)", fontsize=7)
    for ax in axes[:, 0]:
        ax.set_ylabel("pixels (log scale)", fontsize=7)
    fig.suptitle(title + "; grey: the reference", fontsize=9)
    return save(fig, ctx.figure(f"temporal-histograms-{name}"))


def _difference_figure(ctx, pair, name):
    plt = pyplot()
    specs = (REFERENCE, *modes(ctx))
    h, w = pair.before.size
    ib, ia = pair.shared()
    flat = pair.before.pixels[ib]
    images = []
    for spec in specs:
        img = np.full(h * w, np.nan)
        img[flat] = luminance(difference(ctx, pair, spec))
        images.append(img.reshape(h, w))
    s = max(float(np.nanpercentile(np.abs(images[0]), 99.5)), 1e-6)
    fig, axes = plt.subplots(1, len(specs), figsize=(1.5 * len(specs) + 0.8, 2.0), layout="constrained")
    cmap = plt.get_cmap("RdBu_r").with_extremes(bad="#b0b0b0")
    for ax, spec, img in zip(axes, specs, images):
        im = ax.imshow(img, origin="lower", cmap=cmap, vmin=-s, vmax=s, interpolation="nearest")
        ax.set_title(spec.label, fontsize=6)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(im, ax=list(axes), shrink=0.8).set_label("luminance after - before", fontsize=7)
    return save(fig, ctx.figure(f"temporal-difference-{name}"))


def _flicker_figure(ctx, measured):
    plt = pyplot()
    labels = [label for label in next(iter(measured.values()))["modes"] if label != REFERENCE.label]
    fig, ax = plt.subplots(figsize=(7.0, 3.0), layout="constrained")
    width = 0.8 / len(measured)
    for k, (name, d) in enumerate(measured.items()):
        x = np.arange(len(labels)) + (k - (len(measured) - 1) / 2) * width
        ax.bar(x, [d["modes"][lab]["flicker"] for lab in labels], width, color=COLOURS[k % len(COLOURS)], label=name)
    ax.set_xticks(np.arange(len(labels)), labels, rotation=20, ha="right", fontsize=7)
    ax.set_ylabel("flicker (ratio)\nRMS(change - reference change)\n/ RMS(reference change)", fontsize=7)
    ax.legend(fontsize=7)
    ax.grid(axis="y", alpha=0.3)
    return save(fig, ctx.figure("temporal-flicker"))


def _statements(d) -> list[str]:
    m = d["modes"]
    tri = m[PAPER_MODES[0].label]
    ffm = [s.label for s in PAPER_MODES[2:]]
    ref_tail = m[REFERENCE.label]["tail"]
    out = [
        f"Share of pixels whose luminance changes by more than {TAIL:g} (the histogram's right area): the reference "
        f"{100 * ref_tail:.2f} %, " + ", ".join(f"{lab} {100 * m[lab]['tail']:.2f} %" for lab in m if lab != REFERENCE.label)
        + ". The paper finds no peaks there for FFM; FFM modes with more such pixels than the reference "
        "(large changes the exact filter does not make): "
        + (", ".join(lab for lab in ffm if m[lab]["tail"] > ref_tail) or "none") + ".",
    ]
    extent = {lab: metrics.ratio(m[lab]["extent"], tri["extent"]) for lab in ffm}
    same = [lab for lab, r in extent.items() if abs(r - 1) <= SAME]
    out.append(
        "Extent (99.9th percentile of |luminance difference|) over trilinear's: "
        + ", ".join(f"{lab} {fmt(r)}" for lab, r in extent.items())
        + f"; about the same (within {SAME:.0%}), as the paper finds: " + (", ".join(same) or "none") + "."
    )
    for lab in [lab for lab in m if "by_path" in m[lab]]:
        a, t = m[lab]["flicker"], tri["flicker"]
        px, energy = m[lab]["by_path"]["pixels"], m[lab]["by_path"]["flicker_energy"]
        out.append(f"Flicker of {lab} {fmt(a, 4)} against trilinear's {fmt(t, 4)}: "
                   + ("at or below it" if a <= t else f"above it by {100 * (metrics.ratio(a, t) - 1):.1f} %")
                   + f". Its FFM paths (every path but trilinear and bilinear) filter {100 * px['ffm_total']:.1f} % "
                   f"of the pixels and carry {100 * energy['ffm_total']:.1f} % of its squared change error.")
    return out


def section(ctx: ReportContext, pairs: dict[str, list[Pair]] | None = None) -> Section:
    """Figs 19-21: flicker after an epsilon camera move, and over the
    animation; ``pairs``: {"diagonal": [one Pair], "animation": [Pairs]},
    default :func:`views` (bpy)."""
    title = "Temporal coherence (figs 19-21)"
    if pairs is None and all(s.builder is None for s in ctx.scenes):
        return Section(title, "This run has only synthetic footprint sets, no Blender scene: the diagonal view and "
                       "the animation are built with bpy (run it with a scene such as --scenes checkerboard).",
                       {"diagonal": None, "animation": None})
    pairs = views(ctx) if pairs is None else pairs
    measured = {}
    for name, p in pairs.items():
        ctx.progress(f"temporal: {name}, {len(p)} pair{'s' if len(p) > 1 else ''} x {len(modes(ctx)) + 1} modes")
        measured[name] = measure(ctx, p)
    diag = pairs["diagonal"][0]
    anim = pairs["animation"]
    md = [
        f"The checkerboard seen diagonally ({diag.before.size[1]}x{diag.before.size[0]} pixels, the camera yawed "
        f"{YAW_DEG:g} degrees), rendered before and after a sideways camera move of {SHIFT_PX:g} pixel at the "
        "image centre, and the difference of the two images per mode (after - before). Flicker: RMS(the mode's "
        "difference - the reference's difference) / RMS(the reference's difference), over the colour of the "
        "pixels both images cover; 0 is a change exactly like the exact box filter's.",
        "",
        link(ctx, _difference_figure(ctx, diag, "diagonal"), "luminance difference after the move, per mode"),
        "",
        link(ctx, _histogram_figure(ctx, measured["diagonal"], "diagonal",
                                    f"|luminance difference| after a {SHIFT_PX:g}-pixel move, diagonal view"),
             "histograms of the difference image, log scale, per mode"),
        "",
        *[f"- {line}" for line in _statements(measured["diagonal"])],
        "",
        f"The same over camera_animation's consecutive frames {anim[0].before.frame}-{anim[-1].after.frame} "
        f"({len(anim)} pairs):",
        "",
        link(ctx, _histogram_figure(ctx, measured["animation"], "animation",
                                    "|luminance difference| between consecutive frames, camera_animation"),
             "histograms of the frame differences, per mode"),
        "",
        *[f"- {line}" for line in _statements(measured["animation"])],
        "",
        link(ctx, _flicker_figure(ctx, measured), "flicker per mode, both measurements"),
        "",
        "| mode | flicker, diagonal move | flicker, animation | extent, diagonal | extent, animation |",
        "|---|---:|---:|---:|---:|",
    ]
    for spec in modes(ctx):
        dm, am = measured["diagonal"]["modes"][spec.label], measured["animation"]["modes"][spec.label]
        md.append(f"| {spec.label} | {fmt(dm['flicker'])} | {fmt(am['flicker'])} | {fmt(dm['extent'])} "
                  f"| {fmt(am['extent'])} |")
    # The flicker target (ffmip.report.targets) reads the paper's measurement, the diagonal move.
    ctx.facts["flicker"] = {lab: m["flicker"] for lab, m in measured["diagonal"]["modes"].items()}
    ctx.facts["flicker_animation"] = {lab: m["flicker"] for lab, m in measured["animation"]["modes"].items()}
    data = {"yaw_deg": YAW_DEG, "shift_px": SHIFT_PX, "tail": TAIL, **measured}
    return Section(title, "\n".join(md), data)
