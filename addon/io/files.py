"""Image files through OpenImageIO: the bake's float32 RGBA OpenEXR and 8-bit
PNG previews, and texture files read for filtering; colour through
:mod:`ffmip.io.colour` (OCIO). The only hand-written part is the atomic
replace around each write.

Arrays are [row, col, channel] with row 0 at v = 0, the bottom of the image;
files store the top row first, so every read and write flips the rows.

Output bytes depend only on the pixels and the installed OpenImageIO (its
OpenEXR, libpng and zlib): OpenImageIO's EXR writer stamps the current time
into ``capDate`` unless the spec's ``DateTime`` is set, so it is set empty
(OpenImageIO 3.2 then writes no ``capDate``; 3.0 an empty one). No host name
or software name is written by either.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import signal
import threading
from pathlib import Path
from typing import Callable

import numpy as np
import OpenImageIO as oiio

from ..errors import Error
from .colour import ColourConfig, ColourError, builtin_config


class ImageFileError(Error, ValueError):
    """A file (an image, or the bake's stats.json) cannot be read or written:
    not an image OpenImageIO reads, no permission, the disk full, a folder
    where the file should go, ...; the message names the file and why."""


_TEMPORARY = re.compile(r"\.(.+)\.[0-9a-f]{8}\.tmp")


def temporary_target(name: str) -> str | None:
    """The name of the file that ``name`` is a temporary of (as the writers
    here name them: ``.NAME.XXXXXXXX.tmp``), or None if it is not one: what
    a killed process may leave, for a clean-up to recognise."""
    m = _TEMPORARY.fullmatch(name)
    return m.group(1) if m else None


def _reserve_temporary(path: Path) -> Path:
    """Creates an empty, unique hidden file beside ``path``. It is created
    with mode 0666 and the kernel applies the process umask at that moment,
    so the final file gets the mode any new file would (no umask is read or
    changed here)."""
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            return tmp
        except FileExistsError:
            continue


def _write_failed(path: Path, e: OSError) -> ImageFileError:
    return ImageFileError(f"cannot write {str(path)!r}: {e.strerror or e}")


@contextlib.contextmanager
def _interrupts_held():
    """Holds Ctrl-C (SIGINT) back while the block runs and hands it to the
    SIGINT handler after it, so that a write, once begun, finishes or fails
    on its own. A KeyboardInterrupt raised between OpenImageIO's ``open``
    and its ``write_image`` made the close print libpng's "No IDATs written
    into file" on stderr. Only a Python handler (the usual one raises
    KeyboardInterrupt) in the main thread can be held back; elsewhere the
    block runs as it is."""
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or not callable(previous):
        yield
        return
    held = []
    signal.signal(signal.SIGINT, lambda signum, frame: held.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if held:  # raised here, it supersedes any error of the block's: the user asked to stop
            previous(signal.SIGINT, held[0])


def _replace_atomically(path, write: Callable[[Path], None]) -> Path:
    """Calls ``write(tmp)`` on a temporary file beside ``path``, then renames
    it onto ``path``: readers see the old file or the whole new one, and a
    failed or interrupted write leaves no temporary behind. An operating
    system error (no permission, the disk full, a file where a folder should
    be) becomes an :class:`ImageFileError` naming ``path`` and the reason.
    Ctrl-C during the write takes effect when it has ended (and the
    temporary is gone)."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        blocking = next((p for p in reversed(path.parents) if p.exists() and not p.is_dir()), None)
        if blocking is not None:
            raise ImageFileError(f"cannot write {str(path)!r}: {str(blocking)!r} is a file, not a folder") from None
        raise _write_failed(path, e) from None
    try:
        tmp = _reserve_temporary(path)
    except OSError as e:
        raise _write_failed(path, e) from None
    try:
        with _interrupts_held():
            write(tmp)
            os.replace(tmp, path)
    except BaseException as e:  # KeyboardInterrupt too: never leave a temporary
        tmp.unlink(missing_ok=True)
        if isinstance(e, OSError):
            raise _write_failed(path, e) from None
        raise
    return path


def atomic_write(path, data: bytes) -> Path:
    """Writes ``data`` to a temporary file beside ``path`` and renames it onto
    ``path``, so readers see the old file or the whole new one; returns the
    path."""
    return _replace_atomically(path, lambda tmp: tmp.write_bytes(data))


def _rgba(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 4 or 0 in img.shape:
        raise ValueError(f"image must be a non-empty (H, W, 4) RGBA array, got shape {img.shape}")
    return img


def _close_checked(out, path: Path) -> None:
    """Closes the ImageOutput ``out`` and raises :class:`ImageFileError` if
    the close or an earlier call left an error: OpenImageIO's PNG writer
    reports a failed write (a full disk, a file size limit) only as a
    pending error, having returned success."""
    closed = out.close()
    message = out.geterror().strip()
    if not closed or message:
        reason = message.splitlines()[0].strip() if message else "closing the file failed"
        raise ImageFileError(f"cannot write {str(path)!r}: {reason} (is the disk full?)")


def _write_image(path, top_first: np.ndarray, fmt: str, attributes: dict) -> Path:
    """Writes (H, W, 4) ``top_first`` (top row first) in the file format of
    ``path``'s suffix, pixel type ``fmt``, with ``attributes`` on the spec."""
    path = Path(path)
    h, w = top_first.shape[:2]
    spec = oiio.ImageSpec(w, h, 4, fmt)
    spec.channelnames = ("R", "G", "B", "A")
    spec.alpha_channel = 3
    for name, value in attributes.items():
        spec.attribute(name, value)

    def write(tmp: Path) -> None:
        out = oiio.ImageOutput.create(path.suffix.lstrip("."))
        if out is None:
            raise ImageFileError(f"OpenImageIO cannot write {path.suffix} files: {oiio.geterror()}")
        try:
            if not (out.open(str(tmp), spec) and out.write_image(np.ascontiguousarray(top_first))):
                raise ImageFileError(f"cannot write {str(path)!r}: {out.geterror()}")
        except BaseException:
            out.close()
            raise
        _close_checked(out, path)

    return _replace_atomically(path, write)


def write_exr(path, image: np.ndarray) -> Path:
    """Writes ``image`` (H, W, 4) float32 RGBA, row 0 at the bottom, as a
    float32 OpenEXR file: scanline, ZIP compression (16 rows a block),
    colour as given (scene-linear), alpha as given (the bake's mask). The
    values round-trip bit-exactly. Returns the path."""
    img = _rgba(image).astype(np.float32, copy=False)
    return _write_image(path, img[::-1], "float", {"compression": "zip", "DateTime": ""})


def _srgb_bytes(image: np.ndarray, colour: ColourConfig, channels: int) -> np.ndarray:
    """Scene-linear ``image`` (H, W, 4), row 0 at the bottom, as uint8, top
    row first: colour encoded to sRGB through OCIO, alpha (channels 4) as
    given. Quantised by an ImageBuf: the same rounding as handing
    ImageOutput floats, without its slower float-to-8-bit path."""
    img = _rgba(image).astype(np.float32, copy=False)
    out = np.empty(img.shape[:2] + (channels,), np.float32)
    out[..., :3] = colour.from_scene_linear(img[..., :3], "sRGB")
    if channels == 4:
        out[..., 3] = img[..., 3]
    return oiio.ImageBuf(np.ascontiguousarray(out[::-1])).get_pixels(oiio.UINT8)


def write_png(path, image: np.ndarray, colour: ColourConfig | None = None) -> Path:
    """Writes scene-linear ``image`` (H, W, 4), row 0 at the bottom, as an
    8-bit RGBA PNG preview: colour encoded to sRGB through OCIO
    (``colour``: the config; None for OpenImageIO's built-in one), then
    clipped to [0, 1] and rounded to 8 bits by OpenImageIO; alpha as given,
    not premultiplied into the colour. Returns the path."""
    quantised = _srgb_bytes(image, colour or builtin_config(), 4)
    return _write_image(path, quantised, "uint8", {"oiio:UnassociatedAlpha": 1})


def write_gif(path, frames: list[np.ndarray], fps: float, colour: ColourConfig | None = None) -> Path:
    """Writes scene-linear RGBA ``frames`` (each (H, W, 4), row 0 at the
    bottom, all one size) as an animated GIF that loops, one subimage a
    frame at ``fps`` frames per second: colour encoded to sRGB as
    :func:`write_png` does, alpha dropped (GIF has no partial transparency).
    Returns the path."""
    if not frames:
        raise ImageFileError(f"no frames to write to {str(path)!r}")
    colour = colour or builtin_config()
    shape = _rgba(frames[0]).shape
    encoded = []
    for img in frames:
        if _rgba(img).shape != shape:
            raise ValueError(f"every frame must be {shape}, got {img.shape}")
        encoded.append(_srgb_bytes(img, colour, 3))
    spec = oiio.ImageSpec(shape[1], shape[0], 3, "uint8")
    spec.attribute("FramesPerSecond", oiio.TypeDesc("rational"), [int(round(fps * 1000)), 1000])
    spec.attribute("oiio:LoopCount", 0)
    path = Path(path)

    def write(tmp: Path) -> None:
        out = oiio.ImageOutput.create("gif")
        if out is None or not out.supports("multiimage"):
            raise ImageFileError(f"OpenImageIO cannot write animated GIFs: {oiio.geterror()}")
        try:
            if not out.open(str(tmp), [spec] * len(encoded)):
                raise ImageFileError(f"cannot write {str(path)!r}: {out.geterror()}")
            for k, pixels in enumerate(encoded):
                if (k and not out.open(str(tmp), spec, "AppendSubimage")) or not out.write_image(pixels):
                    raise ImageFileError(f"cannot write frame {k} of {str(path)!r}: {out.geterror()}")
        except BaseException:
            out.close()
            raise
        _close_checked(out, path)
        # OpenImageIO's GIF writer reports no failed write at all (a full disk leaves a truncated file):
        # read the last frame back.
        inp = oiio.ImageInput.open(str(tmp))  # found by its contents: the temporary's name does not say
        ok = inp is not None and inp.seek_subimage(len(encoded) - 1, 0) and inp.read_image("uint8") is not None
        message = (inp.geterror() if inp is not None else oiio.geterror()).strip()
        if inp is not None:
            inp.close()
        if not ok:
            raise ImageFileError(f"cannot write {str(path)!r}: it reads back incomplete ({message or 'no error given'}; "
                                 "is the disk full?)")

    return _replace_atomically(path, write)


def read_texture(path, colorspace: str = "auto", colour: ColourConfig | None = None) -> np.ndarray:
    """A texture file read with OpenImageIO as float32 (H, W, 4)
    scene-linear RGBA, row 0 at the bottom (v = 0). Grey files fill R, G and
    B; files without alpha get alpha 1.

    colorspace: the file's colour space, decoded to ``colour.scene_linear``
    through OCIO: any name, alias or role of the config (``colour``; None for
    OpenImageIO's built-in config), "srgb" (the config's sRGB), "linear"
    (already scene-linear), or "auto": the colour space the file declares
    when the config knows it, else sRGB for 8/16-bit integer files and
    scene-linear for float files. Raises :class:`ImageFileError` for a file
    OpenImageIO cannot read, :class:`~ffmip.io.colour.ColourError` for a
    colour space the config cannot decode. Colour comes as the file stores
    it: straight where the format's alpha is straight (PNG), never
    premultiplied by the reader."""
    return read_texture_file(path, colorspace, colour)[0]


def read_texture_file(path, colorspace: str = "auto", colour: ColourConfig | None = None) -> tuple[np.ndarray, str]:
    """:func:`read_texture`'s texels and the config's name of the colour
    space they were decoded from (what "auto", "srgb" or an alias resolved
    to), for a record of what was read."""
    colour = colour or builtin_config()
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # colour as stored (PNG: straight), not premultiplied on read
    inp = oiio.ImageInput.open(str(path), config)
    if inp is None:
        raise ImageFileError(f"cannot read texture {str(path)!r}: {oiio.geterror()}")
    try:
        spec = inp.spec()
        pixels = inp.read_image(0, 0, 0, spec.nchannels, "float")
        if pixels is None:
            raise ImageFileError(f"cannot read texture {str(path)!r}: {inp.geterror()}")
    finally:
        inp.close()
    space = _file_colour_space(colour, spec, colorspace)
    pixels = np.asarray(pixels, np.float32).reshape(spec.height, spec.width, spec.nchannels)
    out = np.ones((spec.height, spec.width, 4), np.float32)
    c = min(spec.nchannels, 4)
    if c <= 2:  # grey (and alpha)
        out[..., :3] = pixels[..., :1]
        if c == 2:
            out[..., 3] = pixels[..., 1]
    else:
        out[..., :c] = pixels[..., :c]
    out[..., :3] = colour.to_scene_linear(out[..., :3], space)
    return np.ascontiguousarray(out[::-1]), space


def _file_colour_space(colour: ColourConfig, spec, colorspace: str) -> str:
    """The config's name of the colour space a file's pixels are in."""
    if colorspace == "linear":
        return colour.scene_linear
    if colorspace == "srgb":
        return colour.resolve("sRGB")
    if colorspace != "auto":
        return colour.resolve(colorspace)
    declared = spec.get_string_attribute("oiio:ColorSpace", "")
    if declared:
        try:
            return colour.resolve(declared)
        except ColourError:  # a name this config does not know: fall back on the pixel type
            pass
    is_float = spec.format.basetype in (oiio.FLOAT, oiio.HALF, oiio.DOUBLE)
    return colour.scene_linear if is_float else colour.resolve("sRGB")
