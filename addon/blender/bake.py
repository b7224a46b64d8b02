"""The camera-view bake of a Blender scene: texture -> MipMap (once) ->
per frame, footprints -> every requested mode -> EXR, PNG, stats.json.

The writing half is bpy-free (``ffmip.bake``); this module gathers the
texture and footprints from bpy and drives it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import api, io
from .. import bake as writer
from ..options import FilterOptions, as_options
from . import scene_footprints as fpm
from . import images


@dataclass
class BakeResult:
    """What :func:`bake_scene` did.

    out: the output folder; modes; frames; files: every file written;
    stats: mode -> per-frame statistics (what stats.json holds);
    last: mode -> RGBA (H, W, 4) of the last frame, in memory;
    mask: the last frame's footprint mask."""

    out: Path
    modes: list
    frames: list
    files: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    last: dict = field(default_factory=dict)
    mask: np.ndarray | None = None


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
    """
    opts = as_options(options, **fields)
    modes = writer.check_modes(modes)
    frame_list = parse_frames(frames, scene)
    out = Path(out)

    # Texture, once.
    if image is None and image_file is None:
        raise writer.BakeError("give the texture: image= (a bpy image or its name) or image_file= (a file)")
    img = images.find_image(image) if image is not None else None
    if image_file is not None:
        texels = io.read_texture(image_file, colorspace, images.blender_colour_config())
        source = {"file": Path(image_file).name, "colorspace": colorspace}
    else:
        texels = images.image_texels(img)
        source = {"image": img.name, "colorspace": img.colorspace_settings.name, "float": bool(img.is_float)}
    if wrap is None:
        if img is not None:
            import bpy

            names = fpm.target_object_names(scene, objects, img)
            wrap = images.image_wrap(img, [bpy.data.objects[n] for n in names])
        else:
            wrap = "repeat"
    mip = api.MipMap(texels[..., :3], wrap=wrap)
    source.update(width=int(texels.shape[1]), height=int(texels.shape[0]))

    # What every mode's stats.json says besides its frames; each records the
    # options it ran with, so that the bake can be re-run from it.
    header = {"texture": source, "scene": scene.name}
    mode_options = {m: opts.replace(mode=m) for m in modes}
    result = BakeResult(out=out, modes=modes, frames=frame_list, stats={m: [] for m in modes})
    bar = io.progress_bar(len(frame_list) * (len(modes) + 1), enabled=progress)
    frame_before = scene.frame_current
    wm = _window_manager() if progress else None
    if wm is not None:
        wm.progress_begin(0, bar.total)  # Blender's own progress (the cursor), where there is a window
    try:
        for frame in frame_list:
            if scene.frame_current != frame:
                scene.frame_set(frame)
            t0 = time.perf_counter()
            fp = fpm.footprints(scene, camera=camera, objects=objects, uv_map=uv_map, image=img if objects is None else None,
                                threads=opts.threads)
            fp_seconds = time.perf_counter() - t0
            bar.set_description_str(f"frame {frame}: footprints", refresh=False)
            bar.update(1)
            header.update(camera=fp.camera, objects=list(fp.objects), size=[fp.shape[1], fp.shape[0]])
            result.mask = fp.mask
            for mode in modes:
                rgba, res, secs = writer.filter_view(mip, fp.quads, fp.mask, mode_options[mode])
                st = writer.view_stats(res, fp.mask, secs if timing else None, mode=mode, frame=frame)
                st["clipped_pixels"] = int(fp.clipped.sum())
                if timing:
                    st["timing"]["footprints_s"] = round(fp_seconds, 6)
                result.files += writer.write_frame(out, mode, frame, rgba)
                result.stats[mode].append(st)
                mode_header = writer.stats_header(mode_options[mode], wrap=wrap, uv_map=uv_map, **header)
                result.files.append(writer.write_stats(out, mode, mode_header, result.stats[mode]))
                result.last[mode] = rgba
                bar.set_description_str(f"frame {frame}: {mode}", refresh=False)
                bar.update(1)
                if wm is not None:
                    wm.progress_update(bar.n)
    finally:
        bar.close()
        if wm is not None:
            wm.progress_end()
        if scene.frame_current != frame_before:
            scene.frame_set(frame_before)
    result.files = sorted(set(result.files))
    return result
