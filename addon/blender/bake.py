"""The camera-view bake of a Blender scene: texture -> MipMap (once) ->
per frame, footprints -> every requested mode -> EXR, PNG, stats.json.

The writing half is bpy-free (``ffmip.bake``); this module gathers the
texture and footprints from bpy and drives it.
"""

from __future__ import annotations

import functools
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import api, io
from .. import bake as writer
from ..io.files import read_texture_file
from ..options import FilterOptions, as_options
from . import scene_footprints as fpm
from . import images


@dataclass
class BakeResult:
    """What :func:`bake_scene` did.

    out: the output folder; modes; frames; files: every file written;
    stats: mode -> per-frame statistics (what stats.json holds, frames kept
    from an earlier bake included);
    last: mode -> RGBA (H, W, 4) of the last frame filtered, in memory;
    mask: the last frame's footprint mask;
    kept: mode -> frames of an earlier bake kept rather than redone (resume);
    empty: frames whose camera saw none of the targets."""

    out: Path
    modes: list
    frames: list
    files: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    last: dict = field(default_factory=dict)
    mask: np.ndarray | None = None
    kept: dict = field(default_factory=dict)
    empty: list = field(default_factory=list)

    def finished_frames(self) -> list:
        """The requested frames every mode has finished (baked or kept)."""
        done = [{st["frame"] for st in self.stats[m]} for m in self.modes]
        return [f for f in self.frames if all(f in d for d in done)]


def print_warning(message: str) -> None:
    """The default ``warn`` of :class:`Bake`: one line on stderr."""
    print(f"ffmip: warning: {message}", file=sys.stderr)


def _window_manager():
    import bpy

    wm = getattr(bpy.context, "window_manager", None)
    return wm if wm is not None and not bpy.app.background else None


def parse_frames(spec, scene) -> list[int]:
    """None -> [current frame]; "N"; "A-B" (inclusive); "A-B:STEP"; or
    "scene" for the scene's frame range."""
    if spec is None:
        return [scene.frame_current]
    if isinstance(spec, (list, tuple, range)):
        return [int(f) for f in spec]
    s = str(spec).strip()
    if s == "scene":
        return list(range(scene.frame_start, scene.frame_end + 1, max(1, scene.frame_step)))
    try:
        step = 1
        if ":" in s:
            s, st = s.split(":")
            step = int(st)
        if "-" in s[1:]:
            k = s.index("-", 1)
            a, b = int(s[:k]), int(s[k + 1 :])
        else:
            a = b = int(s)
    except ValueError:
        raise writer.BakeError(f"frames must be N, A-B, A-B:STEP or scene; got {spec!r}") from None
    if step < 1 or b < a:
        raise writer.BakeError(f"frames {spec!r}: need A <= B and STEP >= 1")
    return list(range(a, b + 1, step))


@dataclass
class FrameView:
    """One frame's footprints as :meth:`Bake.frame_footprints` hands them to
    :meth:`Bake.filter_frame`: numpy arrays and plain values only, so a
    worker thread can filter them while the main thread moves on.

    frame; footprints: :class:`ffmip.blender.Footprints`; seconds: the time
    the footprints took; header: stats.json's header for this frame (a copy)."""

    frame: int
    footprints: fpm.Footprints
    seconds: float
    header: dict

    @functools.cached_property
    def selected(self) -> np.ndarray:
        """The quads of the pixels that see a textured surface, (N, 4, 2):
        gathered at the first mode's filter, once for every mode."""
        return self.footprints.quads[self.footprints.mask]


class Bake:
    """One bake in steps, shared by the blocking :func:`bake_scene` and the
    add-on's modal Bake operator:

    1. :meth:`prepare` reads the texture and builds the MIP map (bpy, main thread);
    2. per frame, :meth:`frame_footprints` (bpy, main thread) and then, per
       mode, :meth:`filter_frame` (no bpy: any thread, one at a time, in frame order);
    3. :meth:`finish` puts the scene's frame back and returns the result
       (bpy, main thread; also after an error or a cancel).

    The arguments are :func:`bake_scene`'s; the cheap checks (options, modes,
    frames, a texture given, an output folder it can write) run here, so a
    bad request fails before any work. :meth:`prepare` then refuses target
    objects that are no meshes and output folders holding files ffmip did
    not write.
    """

    def __init__(self, scene, *, out, image=None, image_file=None, colorspace: str = "auto", modes="all",
                 frames=None, camera=None, objects=None, uv_map=None, options: FilterOptions | None = None,
                 wrap: str | None = None, timing: bool = True, resume: bool = False, clean: bool = False,
                 warn=print_warning, **fields):
        self.options = as_options(options, **fields)
        self.scene = scene
        self.modes = writer.check_modes(modes)
        self.frames = parse_frames(frames, scene)
        if image is None and image_file is None:
            raise writer.BakeError("give the texture: image= (a bpy image or its name) or image_file= (a file)")
        self.out = writer.check_output_folder(out, self.modes)
        self.resume, self.clean, self.warn = resume, clean, warn
        self._source = dict(image=image, image_file=image_file, colorspace=colorspace, wrap=wrap)
        self._view = dict(camera=camera, objects=objects, uv_map=uv_map)
        self._mode_options = {m: self.options.replace(mode=m) for m in self.modes}
        self.timing = timing
        self.result = BakeResult(out=self.out, modes=self.modes, frames=self.frames,
                                 stats={m: [] for m in self.modes})
        self._image = None
        self._mip = None
        self._wrap = None
        self._header = None
        self._frame_before = None
        self._marked = set()  # modes whose folder has this bake's stats.json

    def todo(self, frame: int) -> list[str]:
        """The modes still to bake ``frame`` with (all but those that kept it)."""
        return [m for m in self.modes if frame not in self.result.kept.get(m, ())]

    @property
    def mip(self) -> api.MipMap:
        """The texture's MIP map, built by :meth:`prepare`."""
        if self._mip is None:
            raise RuntimeError("Bake.prepare() must run before Bake.mip")
        return self._mip

    @property
    def steps(self) -> int:
        """Steps in all: per frame left to do, its footprints and each mode to do."""
        return sum(len(todo) + 1 for todo in map(self.todo, self.frames) if todo)

    def prepare(self) -> None:
        """Reads the texture (from the scene's image or the file), checks the
        target objects, builds the MIP map once, and looks at what earlier
        bakes left in the output folder (cleaning it first with ``clean``):
        frames to keep (``resume``), files not to overwrite (refused)."""
        import bpy

        scene, src = self.scene, self._source
        img = images.find_image(src["image"]) if src["image"] is not None else None
        names = fpm.target_object_names(scene, self._view["objects"], img)
        for name in names or ():
            ob = bpy.data.objects[name]
            if ob.type != "MESH" and not (ob.instance_type == "COLLECTION" and ob.instance_collection is not None):
                raise writer.BakeError(f"objects: {name!r} is a {ob.type.lower()} object, not a mesh; ffmip bakes "
                                       "meshes (and collection instances of them)")
        if src["image_file"] is not None:
            texels, space = read_texture_file(src["image_file"], src["colorspace"], images.blender_colour_config())
            source = {"file": Path(src["image_file"]).name, "colorspace": space}
        else:
            texels = images.image_texels(img)
            source = {"image": img.name, "colorspace": img.colorspace_settings.name, "float": bool(img.is_float)}
        wrap = src["wrap"]
        if wrap is None:
            wrap = images.image_wrap(img, [bpy.data.objects[n] for n in names]) if img is not None else "repeat"
        self._image, self._wrap = img, wrap
        self._mip = api.MipMap(texels[..., :3], wrap=wrap)
        source.update(width=int(texels.shape[1]), height=int(texels.shape[0]))
        # What every mode's stats.json says besides its frames and its options.
        self._header = {"texture": source, "scene": scene.name}
        if self.clean:
            writer.clean_output(self.out)
        expected = dict(self._header, size=list(fpm.render_size(scene)))
        if names is not None:
            expected["objects"] = names
        camera = self._view["camera"]
        if camera is not None:
            expected["camera"] = camera if isinstance(camera, str) else camera.name
        for mode in self.modes:
            self._look_at_earlier(mode, expected)
        self._frame_before = scene.frame_current

    def _look_at_earlier(self, mode: str, expected: dict) -> None:
        """Keeps (resume) or reports what an earlier bake left in
        ``out/<mode>``; refuses what resuming cannot keep."""
        earlier = writer.earlier_bake(self.out, mode)
        if earlier.stats is None:
            return
        header = writer.stats_header(self._mode_options[mode], wrap=self._wrap, uv_map=self._view["uv_map"],
                                     **expected)
        listed = sorted(earlier.finished)
        if self.resume:
            diffs = writer.header_differences(earlier.stats, header)
            if diffs and earlier.frame_files:
                raise writer.BakeError(
                    f"{str(earlier.folder)!r} holds frames {writer.describe_frames(listed) or '(none finished)'} of "
                    f"another bake ({'; '.join(diffs[:4])}{'; ...' if len(diffs) > 4 else ''}): "
                    "remove ffmip's files there first (clean=True), or choose another output folder")
            if not diffs:
                self.result.kept[mode] = dict(earlier.finished)
                self.result.stats[mode] = [earlier.finished[f] for f in listed]
            return
        stale = sorted({writer.frame_of_file(p.name) for p in earlier.frame_files} - set(self.frames))
        if stale:
            self.warn(f"{str(earlier.folder)!r} keeps frames {writer.describe_frames(stale)} of an earlier bake, "
                      "which its new stats.json will not list")

    def frame_footprints(self, frame: int) -> FrameView:
        """Sets the scene to ``frame`` and computes its footprints."""
        if self._mip is None:
            raise RuntimeError("Bake.prepare() must run before frame_footprints()")
        scene, view = self.scene, self._view
        if scene.frame_current != frame:
            scene.frame_set(frame)
        t0 = time.perf_counter()
        fp = fpm.footprints(scene, camera=view["camera"], objects=view["objects"], uv_map=view["uv_map"],
                            image=self._image if view["objects"] is None else None, threads=self.options.threads)
        seconds = time.perf_counter() - t0
        header = dict(self._header, camera=fp.camera, objects=list(fp.objects), size=[fp.shape[1], fp.shape[0]])
        if not fp.mask.any():
            if not self.result.empty:
                self.warn(f"frame {frame}: camera {fp.camera!r} sees none of the target objects "
                          f"({', '.join(fp.objects) or 'no mesh'}); its images are empty")
            self.result.empty.append(frame)
        return FrameView(frame=frame, footprints=fp, seconds=seconds, header=header)

    def warm_up(self, view: FrameView) -> None:
        """Filters a sample of ``view``'s footprints (every 16th) with each
        mode, discarding the results: the worker threads start and the MIP
        levels and weight tables the frame reads are built, so that the
        timings :meth:`filter_frame` records afterwards measure filtering,
        not a cold start."""
        quads = view.selected[::16]
        for mode in self.modes:
            api.filter(self._mip, quads, self._mode_options[mode])

    def filter_frame(self, view: FrameView, mode: str) -> list[Path]:
        """Filters one frame with one mode and writes its EXR, PNG and the
        mode's stats.json (atomically); returns the paths written. Touches no bpy data."""
        fp, frame = view.footprints, view.frame
        options = self._mode_options[mode]
        rgba, res, secs = writer.filter_selected(self._mip, view.selected, fp.mask, options)
        st = writer.view_stats(res, fp.mask, secs if self.timing else None, mode=mode, frame=frame)
        st["clipped_pixels"] = int(fp.clipped.sum())
        if self.timing:
            st["timing"]["footprints_s"] = round(view.seconds, 6)
        result = self.result
        # Each mode's stats.json records the options it ran with, so that the bake can be re-run from it.
        header = writer.stats_header(options, wrap=self._wrap, uv_map=self._view["uv_map"], **view.header)
        if mode not in self._marked:  # the folder is ffmip's before its first frame file lands
            writer.write_stats(self.out, mode, header, result.stats[mode])
            self._marked.add(mode)
        written = writer.write_frame(self.out, mode, frame, rgba)
        entries = [e for e in result.stats[mode] if e["frame"] != frame] + [st]
        if result.kept.get(mode):
            entries.sort(key=lambda e: e["frame"])
        result.stats[mode] = entries
        written.append(writer.write_stats(self.out, mode, header, entries))
        result.files += written
        result.last[mode] = rgba
        result.mask = fp.mask
        return written

    def finish(self) -> BakeResult:
        """Puts the scene back on the frame it was on; returns :attr:`result`
        with the files written so far."""
        if self._frame_before is not None and self.scene.frame_current != self._frame_before:
            self.scene.frame_set(self._frame_before)
        self.result.files = sorted(set(self.result.files))
        return self.result

    def run(self, *, progress: bool = True, warm_up: bool = False) -> BakeResult:
        """The whole bake, blocking: :meth:`prepare`, every frame and mode
        still to do, :meth:`finish` (also after an error or a
        KeyboardInterrupt, which propagate with :attr:`result` holding what
        was finished). ``progress``: a bar on stderr (and Blender's cursor
        where there is a window); ``warm_up``: :meth:`warm_up` on the first
        frame before it is timed."""
        self.prepare()
        bar = io.progress_bar(self.steps, enabled=progress)
        wm = _window_manager() if progress else None
        if wm is not None:
            wm.progress_begin(0, bar.total)  # Blender's own progress (the cursor), where there is a window
        try:
            for frame in self.frames:
                modes = self.todo(frame)
                if not modes:
                    continue
                view = self.frame_footprints(frame)
                bar.set_description_str(f"frame {frame}: footprints", refresh=False)
                bar.update(1)
                if warm_up:
                    self.warm_up(view)
                    warm_up = False
                for mode in modes:
                    self.filter_frame(view, mode)
                    bar.set_description_str(f"frame {frame}: {mode}", refresh=False)
                    bar.update(1)
                    if wm is not None:
                        wm.progress_update(bar.n)
        finally:
            bar.close()
            if wm is not None:
                wm.progress_end()
            self.finish()
        return self.result


def bake_scene(
    scene,
    *,
    out,
    image=None,
    image_file=None,
    colorspace: str = "auto",
    modes="all",
    frames=None,
    camera=None,
    objects=None,
    uv_map=None,
    options: FilterOptions | None = None,
    wrap: str | None = None,
    timing: bool = True,
    progress: bool = True,
    resume: bool = False,
    clean: bool = False,
    warm_up: bool = False,
    warn=print_warning,
    **fields,
) -> BakeResult:
    """Bakes the camera view of ``scene`` with each mode.

    Args:
        out: output folder; files go to ``out/<mode>/`` (see ``ffmip.bake``).
        image: the scene's texture (``bpy.types.Image`` or name); it also
            picks the default target objects (meshes whose material uses it).
        image_file: a texture file instead (read with OpenImageIO), with
            ``colorspace`` "auto", "srgb", "linear" or a colour space of
            Blender's OCIO configuration (see ``ffmip.io.read_texture``); targets then default to
            every visible mesh unless ``objects`` or ``image`` says otherwise.
        modes: list or comma-separated names, or "all".
        frames: see :func:`parse_frames`; default the current frame.
        camera, objects, uv_map: as :func:`ffmip.blender.footprints`.
        options: the :class:`ffmip.FilterOptions` every mode runs with (its
            ``mode`` replaced by each of ``modes``); default the defaults.
            ``threads`` also bounds the rasteriser's threads (results do not
            depend on it).
        **fields: FilterOptions fields overriding ``options`` (``M=32``,
            ``threads=2``, ...).
        wrap: one of ``ffmip.WRAPS``; default from the Image Texture node's
            extension (else repeat).
        timing: write wall times into stats.json (False: null, so reruns give
            identical bytes everywhere).
        progress: a progress bar on stderr.
        resume: keep the frames an earlier bake with the same options,
            texture and view finished in ``out`` (stats.json lists them and
            both files exist) and bake only the rest; an earlier bake of
            another kind there is refused. False: every frame is baked and
            ffmip's own files are overwritten (frames of an earlier bake
            that this one does not redo stay, with a warning).
        clean: first remove what earlier bakes wrote in ``out``
            (:func:`ffmip.bake.clean_output`: frame files and stats.json in
            ffmip's mode folders, nothing else).
        warm_up: filter a sample of the first frame with every mode before
            timing it (see :meth:`Bake.warm_up`).
        warn: called with each warning, one line (the camera sees no
            target, frames of an earlier bake left in ``out``); default:
            printed on stderr.

    Files ffmip did not write (frame files without ffmip's stats.json
    beside them) are never overwritten: the bake is refused.
    """
    return Bake(scene, out=out, image=image, image_file=image_file, colorspace=colorspace, modes=modes, frames=frames,
                camera=camera, objects=objects, uv_map=uv_map, options=options, wrap=wrap, timing=timing,
                resume=resume, clean=clean, warn=warn, **fields).run(progress=progress, warm_up=warm_up)
