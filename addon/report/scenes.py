"""The report's scenes: each Blender scene of ``ffmip.blender.scenes.BUILDERS``
built in-process and turned into footprints, plus the standard synthetic
footprint sets.

A builder scene's texture and footprints come from ``ffmip.blender.bake.Bake``
(the same texture read, wrap and footprints a real bake uses), so the report
measures what a bake would filter. The bake's own wall time per frame is
measured here too, on the first builder scene, while its bpy scene exists.
bpy is imported only by :func:`build` when it builds a Blender scene.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field

import numpy as np

from .. import api, synthetic
from .context import ModeSpec, Scene

#: Full run: image size and texture size of every builder scene (the paper's 600 x 600).
FULL_SIZE, FULL_TEXTURE = 600, 1024
#: Quick run: small images, small textures.
QUICK_SIZE, QUICK_TEXTURE = 96, 256
#: The builder scenes of a quick run, unless --scenes names others.
QUICK_BUILDERS = ("checkerboard", "map")
#: Frames of the camera animation (of its 48) the report measures.
ANIMATION_FRAMES = (1, 24, 48)
#: Builders without a ``texture`` argument (their texture is fixed).
FIXED_TEXTURE = {"map"}
#: Builders whose texture is not the checkerboard: tiny_texture's is 4 texels (its point).
OWN_TEXTURE = {"tiny_texture"}
#: The synthetic textures the standard footprint sets are filtered on.
SYNTHETIC_TEXTURES = {"checkerboard": synthetic.checkerboard, "value_noise": synthetic.value_noise}
#: Footprints a synthetic set has: full (the benchmark's), quick.
FULL_FOOTPRINTS, QUICK_FOOTPRINTS = 40000, 2000

TITLES = {
    "checkerboard": "the paper's checkerboard plane at a grazing angle",
    "map": "a real-texture map plane",
    "tunnel": "a checkerboard tunnel",
    "sphere": "a textured UV sphere",
    "camera_animation": "the checkerboard plane under a moving camera",
    "grazing_89": "the checkerboard plane seen 1 degree above it",
    "seam": "a UV seam",
    "tiny_texture": "a 4-texel texture repeated 400 times",
}


@dataclass
class Scenes:
    """What :func:`build` returns.

    scenes: in page order; bake_seconds: {mode label: wall seconds of one
    bake frame (footprints, filtering, EXR + PNG + stats.json written)} on
    ``bake_scene``; bake_scene: the key of the scene those were measured on
    (None: no builder scene, no bake timed).
    """

    scenes: list[Scene]
    bake_seconds: dict[str, float] = field(default_factory=dict)
    bake_scene: str | None = None


def names(quick: bool) -> list[str]:
    """The scene names a run builds by default, builder scenes first."""
    from ..blender.scenes import BUILDERS

    builders = list(QUICK_BUILDERS) if quick else list(BUILDERS)
    sets = ["aniso_16"] if quick else list(synthetic.standard_sets(16, 1))
    return builders + [f"synthetic:{s}" for s in sets]


def build(quick: bool, wanted: list[str] | None, modes: list[ModeSpec], progress) -> Scenes:
    """Builds the scenes ``wanted`` (builder names and "synthetic:<set>"
    names; None: :func:`names`), times one bake frame of each of ``modes``
    on the first builder scene, and returns them.

    Raises:
        ffmip.OptionValueError: an unknown scene name.
    """
    from ..errors import OptionValueError

    known = names(False)
    wanted = names(quick) if wanted is None else wanted
    unknown = [w for w in wanted if w not in known]
    if unknown:
        raise OptionValueError(f"unknown scene{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; "
                               f"the scenes are {', '.join(known)}")
    out = Scenes([])
    for name in wanted:
        if name.startswith("synthetic:"):
            out.scenes += _synthetic(name.split(":", 1)[1], quick)
            progress(f"scene {name}: {out.scenes[-1].pixel_count} footprints a texture")
            continue
        timed = modes if out.bake_scene is None else []
        built, seconds = _builder(name, quick, timed)
        if timed:
            out.bake_seconds, out.bake_scene = seconds, built[0].key
        out.scenes += built
        progress(f"scene {name}: {', '.join(f'{s.key} {s.pixel_count} px' for s in built)}")
    return out


def _builder_args(name: str, quick: bool) -> dict:
    size, texture = (QUICK_SIZE, QUICK_TEXTURE) if quick else (FULL_SIZE, FULL_TEXTURE)
    args = {"size": size}
    if name not in FIXED_TEXTURE | OWN_TEXTURE:
        args["texture"] = texture
    return args


def _builder(name: str, quick: bool, timed: list[ModeSpec]) -> tuple[list[Scene], dict[str, float]]:
    from ..blender import bake, scenes

    args = _builder_args(name, quick)
    bscene = scenes.BUILDERS[name](**args)
    image = scenes.IMAGES[name]
    frames = list(ANIMATION_FRAMES) if name == "camera_animation" else [bscene.frame_current]
    with tempfile.TemporaryDirectory(prefix="ffmip-report-bake-") as tmp:
        if timed:  # warm-up: the first bake of a process also loads the image writers
            _bake_frame_seconds(bscene, image, timed[0], frames[0], tmp)
        seconds = {spec.label: _bake_frame_seconds(bscene, image, spec, frames[0], tmp) for spec in timed}
        b = bake.Bake(bscene, out=tmp, image=image, modes=["reference"], frames=frames)
        b.prepare()
        built = []
        for frame in frames:
            fp = b.frame_footprints(frame).footprints
            h, w = fp.shape
            key = f"{name}@{frame}" if len(frames) > 1 else name
            built.append(Scene(name, TITLES.get(name, name), (h, w), np.ascontiguousarray(fp.quads[fp.mask]),
                               np.flatnonzero(fp.mask).astype(np.int64), b.mip, name, args, image, frame, key))
        b.finish()
    return built, seconds


def _bake_frame_seconds(bscene, image: str, spec: ModeSpec, frame: int, tmp: str) -> float:
    """Wall seconds of one frame of a one-mode bake of ``spec``: footprints,
    filtering and the files written (the texture read and MIP build happen
    once a bake, before its frames, and are not counted)."""
    from ..blender import bake

    b = bake.Bake(bscene, out=tmp, image=image, modes=[spec.options.mode], options=spec.options, frames=[frame])
    b.prepare()
    t0 = time.perf_counter()
    b.filter_frame(b.frame_footprints(frame), spec.options.mode)
    seconds = time.perf_counter() - t0
    b.finish()
    return seconds


def _synthetic(set_name: str, quick: bool) -> list[Scene]:
    """One Scene per synthetic texture for footprint set ``set_name``."""
    tex_size = QUICK_TEXTURE if quick else FULL_TEXTURE
    n = QUICK_FOOTPRINTS if quick else FULL_FOOTPRINTS
    quads = synthetic.standard_sets(tex_size, n)[set_name]
    textures = ["checkerboard"] if quick else list(SYNTHETIC_TEXTURES)
    out = []
    for tex in textures:
        mip = api.MipMap(SYNTHETIC_TEXTURES[tex](tex_size)[..., :3])
        out.append(Scene(f"synthetic:{set_name}", f"synthetic {set_name} footprints on the {tex.replace('_', ' ')}",
                         (1, len(quads)), quads, np.arange(len(quads), dtype=np.int64), mip, None,
                         {"tex_size": tex_size, "n": n, "texture": tex}, None, 0, f"synthetic:{set_name}:{tex}"))
    return out
