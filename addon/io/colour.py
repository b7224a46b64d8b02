"""Colour spaces through OpenColorIO, as OpenImageIO exposes it
(``OpenImageIO.ColorConfig`` to load and query a configuration,
``ImageBufAlgo.colorconvert`` to apply it); no transfer function or matrix is
written here.

A :class:`ColourConfig` is one OCIO configuration and the scene-linear space
pixels are decoded to. Inside Blender that is the configuration Blender runs
with (``ffmip.blender.images.blender_colour_config``) and its ``scene_linear``
role, so a byte image in any colour space Blender offers (sRGB, AgX Base sRGB,
ACEScg, Filmic Log, Linear Rec.2020, Display P3, Non-Color, ...) decodes to the
values Blender itself would render with. Without Blender it is OpenImageIO's
built-in configuration (``ocio://default``, the ACES CG config) decoding to its
"Linear Rec.709 (sRGB)", which is Blender's default scene-linear space, rather
than that config's own ``scene_linear`` role (ACEScg).

OCIO's CPU path evaluates the sRGB curve with a fast approximation: over the
256 byte values it is off the IEC 61966-2-1 formula by at most 2.4e-5
(absolute; 1.0 decodes to 1.0000241) and 2.5e-4 (relative), under 0.3 % of
an 8-bit step everywhere (measured with OCIO 2.4.1 and 2.5.1, the built-in
and Blender 4.2/4.5/5.3 configs alike). Blender decodes through the same OCIO,
so that is kept rather than a hand-written formula.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from ..errors import Error

BUILTIN = "ocio://default"
BUILTIN_SCENE_LINEAR = "Linear Rec.709 (sRGB)"


class ColourError(Error, ValueError):
    """A colour configuration or colour space cannot be used as asked; the
    message says which and why."""


@functools.lru_cache(maxsize=1)
def builtin_config() -> ColourConfig:
    """OpenImageIO's built-in configuration, loaded once."""
    return ColourConfig()


class ColourConfig:
    """An OCIO configuration loaded through ``OpenImageIO.ColorConfig``.

    path: an ``.ocio`` file, or None for OpenImageIO's built-in configuration
    (never the ``$OCIO`` environment variable: the result must not depend on
    it). Raises :class:`ColourError` when OCIO cannot read the file (e.g. a
    config newer than the OCIO inside OpenImageIO: Blender 5.3's config is
    OCIO profile 2.5, which OCIO 2.4 refuses).

    Attributes: ``path`` (as given to OCIO), ``scene_linear`` (the space
    :meth:`to_scene_linear` decodes to), ``names`` (every colour space, in the
    config's order)."""

    def __init__(self, path: str | Path | None = None):
        if path is None:
            self.path, scene_linear = BUILTIN, BUILTIN_SCENE_LINEAR
        else:
            if not Path(path).is_file():
                raise ColourError(f"no OCIO configuration file at {str(path)!r}")
            self.path, scene_linear = str(path), "scene_linear"
        self._config = oiio.ColorConfig(self.path)
        error = self._config.geterror()
        if error:
            ocio = oiio.get_string_attribute("opencolorio_version")
            raise ColourError(f"OpenImageIO {oiio.VERSION_STRING} (OCIO {ocio}) cannot load {self.path!r}: {error}")
        # OpenImageIO's shared default ColorConfig keeps its OCIO processors; a conversion with a
        # config named by path re-reads that config on every call. Use the shared one when it is
        # this config (the built-in one, no $OCIO).
        self._shared = self.path == BUILTIN and oiio.ColorConfig().configname() == BUILTIN
        self.names = tuple(self._config.getColorSpaceNames())
        self.scene_linear = self.resolve(scene_linear)

    def __repr__(self) -> str:
        return f"ColourConfig({self.path!r}, scene_linear={self.scene_linear!r})"

    def resolve(self, space: str) -> str:
        """The config's own name of ``space`` (a name, alias or role);
        :class:`ColourError` when the config has no such space."""
        name = self._config.resolve(str(space))
        if name not in self.names:
            raise ColourError(f"colour space {space!r} is not in the OCIO configuration {self.path!r} "
                              f"(it has {', '.join(self.names)})")
        return name

    def to_scene_linear(self, rgb: np.ndarray, space: str) -> np.ndarray:
        """``rgb`` (H, W, 3) float, encoded in ``space``, decoded to
        :attr:`scene_linear` as float32 (H, W, 3). Data spaces (Non-Color)
        come back unchanged."""
        return self.convert(rgb, space, self.scene_linear)

    def from_scene_linear(self, rgb: np.ndarray, space: str) -> np.ndarray:
        """Scene-linear ``rgb`` (H, W, 3) encoded into ``space``, float32."""
        return self.convert(rgb, self.scene_linear, space)

    def convert(self, rgb: np.ndarray, source: str, target: str) -> np.ndarray:
        """``rgb`` (H, W, 3) from colour space ``source`` to ``target``,
        float32 (H, W, 3). Colour only: no alpha is (un)premultiplied."""
        src, dst = self.resolve(source), self.resolve(target)
        rgb = np.asarray(rgb, np.float32)
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"rgb must be (H, W, 3), got shape {rgb.shape}")
        if src == dst or rgb.size == 0:
            return rgb.copy()
        buf = oiio.ImageBuf(np.ascontiguousarray(rgb))
        if self._shared:
            out = oiio.ImageBufAlgo.colorconvert(buf, src, dst, False)
        else:
            out = oiio.ImageBufAlgo.colorconvert(buf, src, dst, False, "", "", self.path)
        if out.has_error:
            raise ColourError(f"OCIO cannot convert {src!r} to {dst!r} with {self.path!r}: {out.geterror()}")
        return np.asarray(out.get_pixels(oiio.FLOAT), np.float32).reshape(rgb.shape)
