"""The report's shared types: what a scene, a mode and a mode's result are,
and :class:`ReportContext`, which every section and peer module reads.

The context filters each (scene, mode) once and caches the result, so the
sections that show the same mode (plots, panels, levels) share one run and
one set of numbers. Timings are added to a cached result by
:mod:`ffmip.report.measure`; a result that was never timed has None there.

bpy-free: a Scene holds only arrays and the MipMap, already built.
"""

from __future__ import annotations

import dataclasses
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import api
from ..options import FilterOptions

#: The family of ffmip's own modes; peers name their own ("oiio", "cycles").
FFMIP = "ffmip"


def slug(text: str) -> str:
    """``text`` as a file-name part: lower case, runs of anything but
    letters, digits, '.' and '_' become one '-' ("ffm M=16 midpoint" ->
    "ffm-m-16-midpoint")."""
    s = re.sub(r"[^a-z0-9._]+", "-", text.lower()).strip("-")
    if not s:
        raise ValueError(f"slug: {text!r} has no letter or digit to name a file by")
    return s


def mode_label(options: FilterOptions) -> str:
    """The short, unique label of ffmip options: the mode, then M and
    snapping for the FFM modes, then every other field that differs from its
    default ("ffm M=16 midpoint", "ffm_adaptive M=16 midpoint preset=best",
    "trilinear"). Threads never count: results do not depend on them."""
    default = FilterOptions(mode=options.mode)
    parts = [options.mode]
    if options.mode in ("ffm", "ffm_adaptive", "ffm_exact"):
        parts += [f"M={options.M}", options.snapping]
    skip = {"mode", "M", "snapping", "threads"}
    parts += [f"{k}={v}" for k, v in options.to_dict().items()
              if k not in skip and v != getattr(default, k)]
    return " ".join(parts)


@dataclass(frozen=True)
class ModeSpec:
    """One filter configuration: one point on a plot, one column of a table.

    label: unique; file names use :func:`slug` of it.
    options: the ffmip options; None for a peer's configuration.
    family: "ffmip" for ffmip's modes; a peer's own name otherwise.
    """

    label: str
    options: FilterOptions | None
    family: str

    @classmethod
    def of(cls, mode: str, **options) -> "ModeSpec":
        """ffmip's spec for ``mode`` and options (``ffmip.filter``'s fields),
        labelled by :func:`mode_label`."""
        opt = FilterOptions(mode=mode, **options)
        return cls(mode_label(opt), opt, FFMIP)

    @property
    def slug(self) -> str:
        return slug(self.label)


#: The mode every error is measured against.
REFERENCE = ModeSpec.of("reference")


@dataclass
class Scene:
    """One view's footprints and its texture.

    name: "checkerboard", "map", ... (a BUILDERS key) or "synthetic:<set>".
    size: (height, width) of the image in pixels; (1, n) for synthetic sets.
    quads: float64 (n, 4, 2) footprints of the masked pixels only.
    pixels: int64 (n,) flat index (row * width + col) of each quad, row 0 at
        the bottom (Blender's order).
    mip: the texture, scene-linear float32.
    builder: the ``ffmip.blender.scenes.BUILDERS`` key; None for synthetic.
    builder_args: the keyword arguments the builder was called with.
    image_name: ``ffmip.blender.scenes.IMAGES[builder]``; None for synthetic.
    frame: the scene frame of these footprints.
    key: unique among the report's scenes, for caches and file names
        (:func:`slug`); default ``name`` (an animation's frames set their own,
        e.g. "camera_animation@12").
    """

    name: str
    title: str
    size: tuple[int, int]
    quads: np.ndarray
    pixels: np.ndarray
    mip: api.MipMap
    builder: str | None
    builder_args: dict
    image_name: str | None
    frame: int
    key: str = ""

    def __post_init__(self):
        if not self.key:
            self.key = self.name
        n = len(self.quads)
        if self.quads.shape != (n, 4, 2) or self.pixels.shape != (n,):
            raise ValueError(f"scene {self.key!r}: quads {self.quads.shape} and pixels {self.pixels.shape} "
                             "must be (n, 4, 2) and (n,)")

    @property
    def slug(self) -> str:
        return slug(self.key)

    @property
    def pixel_count(self) -> int:
        return len(self.quads)


@dataclass
class ModeResult:
    """One mode's run on one scene; arrays follow ``scene.quads``.

    colors: float32 (n, C) scene-linear.
    level, texels, path: ``ffmip.FilterResult``'s (float32 MIP level, int32
        texels fetched, uint8 ``ffmip.FilterPath``), each (n,); None for peers.
    ns_per_pixel_1, ns_per_pixel_all: median nanoseconds a pixel on one
        thread and on all (None: not timed).
    seconds_per_frame: wall seconds a whole frame took, for peers that render
        frames (Cycles); None otherwise.
    """

    spec: ModeSpec
    colors: np.ndarray
    level: np.ndarray | None = None
    texels: np.ndarray | None = None
    path: np.ndarray | None = None
    ns_per_pixel_1: float | None = None
    ns_per_pixel_all: float | None = None
    seconds_per_frame: float | None = None
    notes: str = ""


@dataclass
class Section:
    """One part of the page.

    markdown: its body (no title); images as ``![alt](figures/x.png)``,
        relative to the report folder.
    data: the JSON-able numbers it shows, written to ``data/<slug>.json``.
    """

    title: str
    markdown: str
    data: dict = field(default_factory=dict)

    @property
    def slug(self) -> str:
        return slug(self.title)


class ReportContext:
    """What every section sees: the report folder, the scenes, the modes,
    and cached results.

    out: the report folder; quick: the quick variant (small scenes, few modes);
    scenes: the scenes, in page order; modes: ffmip's modes to compare (the
    reference is not among them); peers: peer modules (see
    :mod:`ffmip.report.peers`), each asked once per scene; started: the
    ``time.perf_counter()`` the progress lines count from (default: now).
    """

    def __init__(self, out: Path, *, quick: bool, scenes: list[Scene], modes: list[ModeSpec], peers=(),
                 started: float | None = None):
        self.out = Path(out)
        self.quick = quick
        self.scenes = list(scenes)
        self.modes = list(modes)
        self.peers = list(peers)
        #: why a peer gave no results: {peer name: reason}, the first reason each
        self.peer_unavailable: dict[str, str] = {}
        #: numbers measured once and read by several sections, by name:
        #: "measures" (ffmip.report.measure.measures), "bake_seconds" ({mode
        #: label: wall seconds of one bake frame}) and "bake_scene" (its scene
        #: key); "flicker" ({mode label: flicker}) where a temporal section
        #: measured it, for the targets
        self.facts: dict = {}
        keys = [s.key for s in self.scenes]
        if len(set(keys)) != len(keys):
            raise ValueError(f"scene keys must be unique, got {keys}")
        labels = [m.label for m in self.modes]
        if len(set(labels)) != len(labels):
            raise ValueError(f"mode labels must be unique, got {labels}")
        self._results: dict[tuple[str, str], ModeResult] = {}
        self._peer_results: dict[str, list[ModeResult]] = {}
        self._start = time.perf_counter() if started is None else started

    # ---- Results ----------------------------------------------------------------------

    def result(self, scene: Scene, spec: ModeSpec) -> ModeResult:
        """``spec``'s result on ``scene``, filtered once (all threads,
        untimed) and cached; a peer's spec comes from :meth:`peer_results`.

        Raises:
            KeyError: a peer spec that the peer did not return for ``scene``.
        """
        if spec.options is None:
            for r in self.peer_results(scene):
                if r.spec == spec:
                    return r
            raise KeyError(f"peer mode {spec.label!r} has no result on scene {scene.key!r}")
        key = (scene.key, spec.label)
        if key not in self._results:
            fr = api.filter(scene.mip, scene.quads, dataclasses.replace(spec.options, threads=0))
            self._results[key] = ModeResult(spec, fr.colors, fr.level, fr.texels, fr.path)
        return self._results[key]

    def reference(self, scene: Scene) -> ModeResult:
        """The reference's result on ``scene`` (mode "reference")."""
        return self.result(scene, REFERENCE)

    def set_timing(self, scene: Scene, spec: ModeSpec, ns_per_pixel_1: float, ns_per_pixel_all: float) -> None:
        """Records the median ns/pixel of ffmip mode ``spec`` on ``scene``
        (one thread, all threads) on its cached result."""
        r = self.result(scene, spec)
        self._results[(scene.key, spec.label)] = dataclasses.replace(
            r, ns_per_pixel_1=ns_per_pixel_1, ns_per_pixel_all=ns_per_pixel_all)

    def peer_results(self, scene: Scene) -> list[ModeResult]:
        """Every peer's results on ``scene``, each peer asked once per scene.
        A peer that raises :class:`~ffmip.report.peers.PeerUnavailable` adds
        nothing; its first reason is kept in :attr:`peer_unavailable`."""
        from .peers import PeerUnavailable, peer_name

        if scene.key not in self._peer_results:
            found = []
            for peer in self.peers:
                name = peer_name(peer)
                try:
                    got = peer.results(self, scene)
                except PeerUnavailable as e:
                    self.peer_unavailable.setdefault(name, e.reason)
                    self.progress(f"peer {name} unavailable on {scene.key}: {e.reason}")
                    continue
                for r in got:
                    if r.spec.options is not None or r.spec.family == FFMIP:
                        raise ValueError(f"peer {name} returned {r.spec.label!r}: a peer's spec has options None "
                                         "and its own family")
                    if r.colors.shape[0] != scene.pixel_count:
                        raise ValueError(f"peer {name} returned {r.colors.shape[0]} colours for {r.spec.label!r} "
                                         f"on {scene.key!r}, which has {scene.pixel_count} pixels")
                found += got
            self._peer_results[scene.key] = found
        return self._peer_results[scene.key]

    def all_results(self, scene: Scene) -> list[ModeResult]:
        """ffmip's modes (in :attr:`modes` order), then every peer's, on ``scene``."""
        return [self.result(scene, m) for m in self.modes] + self.peer_results(scene)

    # ---- Images and files -------------------------------------------------------------

    def image(self, scene: Scene, colors: np.ndarray) -> np.ndarray:
        """The (H, W, C) float32 image of per-pixel ``colors`` (n, C) on
        ``scene``: unmasked pixels 0, row 0 at the bottom (Blender's order;
        flip rows to show it)."""
        colors = np.asarray(colors)
        if colors.ndim != 2 or colors.shape[0] != scene.pixel_count:
            raise ValueError(f"image: colors must be (n, C) with n = {scene.pixel_count}, got {colors.shape}")
        h, w = scene.size
        img = np.zeros((h * w, colors.shape[1]), np.float32)
        img[scene.pixels] = colors
        return img.reshape(h, w, colors.shape[1])

    def figure(self, name: str) -> Path:
        """The path of figure ``name``: ``out/figures/<name>.png``, its folder
        made. ``name`` is a file-name part (see :func:`slug`)."""
        if name != slug(name):
            raise ValueError(f"figure name {name!r} is not a slug; use ffmip.report.context.slug({name!r})")
        folder = self.out / "figures"
        folder.mkdir(parents=True, exist_ok=True)
        return folder / f"{name}.png"

    def progress(self, what: str) -> None:
        """One line on stderr, with the seconds since the report started."""
        progress_line(self._start, what)


def progress_line(start: float, what: str) -> None:
    """Prints "[report  12.3 s] what" on stderr: seconds since ``start`` (a ``time.perf_counter()``)."""
    print(f"[report {time.perf_counter() - start:7.1f} s] {what}", file=sys.stderr, flush=True)
