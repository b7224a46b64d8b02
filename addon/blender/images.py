"""bpy images as ffmip textures: scene-linear float32 (H, W, 4), row 0 at
the bottom (v = 0), which is the order ``Image.pixels`` already has.

What ``Image.pixels`` holds depends on the buffer (checked on bpy 4.5 and
5.3): a float buffer (EXR, HDR, float generated images) is already
scene-linear, Blender having decoded it from the image's colour space on
load (it equals OCIO's conversion of the file's values to ``scene_linear``
exactly); a byte buffer (PNG, JPEG, byte generated images) holds the stored
values in the image's colour space, whatever that space is. Byte buffers are
decoded here through OCIO (``ffmip.io.colour``) with the configuration the
running Blender uses, so every colour space Blender offers for an image
decodes as Blender decodes it; a space OCIO cannot invert is refused with the
image's name.
"""

from __future__ import annotations

import functools
import os

import numpy as np

from ..bake import BakeError
from ..io import ColourConfig, ColourError


def blender_colour_config() -> ColourConfig:
    """The OCIO configuration the running Blender uses: ``$OCIO`` when set
    (Blender honours it too), else the ``colormanagement/config.ocio`` that
    this Blender ships."""
    import bpy

    # bpy 4.x's system_resource(path=...) finds folders only, so ask for the folder.
    path = os.environ.get("OCIO") or os.path.join(
        bpy.utils.system_resource("DATAFILES", path="colormanagement"), "config.ocio")
    return _load_config(path)


@functools.lru_cache(maxsize=4)
def _load_config(path: str) -> ColourConfig:
    return ColourConfig(path)


def find_image(name_or_image):
    """A ``bpy.types.Image`` from itself or its name."""
    import bpy

    if isinstance(name_or_image, bpy.types.Image):
        return name_or_image
    img = bpy.data.images.get(name_or_image)
    if img is None:
        have = ", ".join(repr(i.name) for i in bpy.data.images) or "none"
        raise BakeError(f"no image named {name_or_image!r} (images: {have})")
    return img


def image_texels(image) -> np.ndarray:
    """The image's pixels as scene-linear float32 (H, W, 4), row 0 at v = 0.
    Works for file, packed and generated images, byte or float, in any colour
    space Blender's OCIO configuration can decode."""
    image = find_image(image)
    if image.type in ("RENDER_RESULT", "COMPOSITING") or image.source not in ("FILE", "GENERATED"):
        raise BakeError(
            f"image {image.name!r} is a {image.source.lower()} {image.type.lower()} image; "
            "ffmip bakes still images (files, packed or generated), not UDIM tiles, movies or render results"
        )
    w, h = image.size
    if w == 0 or h == 0:
        where = f" (file {image.filepath!r})" if image.filepath else ""
        raise BakeError(f"image {image.name!r} has no pixels; is its file missing?{where}")
    channels = image.channels
    px = np.empty(w * h * channels, np.float32)
    image.pixels.foreach_get(px)
    px = px.reshape(h, w, channels)
    out = np.ones((h, w, 4), np.float32)
    if channels >= 3:
        out[..., :3] = px[..., :3]
        if channels == 4:
            out[..., 3] = px[..., 3]
    else:
        out[..., :3] = px[..., :1]
        if channels == 2:
            out[..., 3] = px[..., 1]
    if not image.is_float:
        space = image.colorspace_settings.name
        try:
            out[..., :3] = blender_colour_config().to_scene_linear(out[..., :3], space)
        except ColourError as e:
            raise BakeError(f"image {image.name!r} is in colour space {space!r}, which ffmip cannot decode: {e}; "
                            "choose another colour space for it, or bake from the file with --image-file") from e
    if not np.isfinite(out).all():
        raise BakeError(f"image {image.name!r} has NaN or infinite pixels")
    return out


# The Image Texture node's extension -> ffmip's wrap (every extension Blender has).
EXTENSION_WRAPS = {"REPEAT": "repeat", "EXTEND": "clamp", "CLIP": "black", "MIRROR": "mirror"}


def image_wrap(image, objects=()) -> str:
    """The ffmip wrap matching the Image Texture node's extension for this
    image in the objects' materials: REPEAT -> repeat, EXTEND -> clamp,
    CLIP -> black, MIRROR -> mirror (the first node found; repeat if none)."""
    for ob in objects:
        for slot in getattr(ob, "material_slots", ()):
            mat = slot.material
            if mat is None or mat.node_tree is None:
                continue
            for node in mat.node_tree.nodes:
                if node.type == "TEX_IMAGE" and node.image == image:
                    return EXTENSION_WRAPS[node.extension]
    return "repeat"
