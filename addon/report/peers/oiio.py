"""OpenImageIO's TextureSystem (the engine behind OSL's texture lookups) as
a peer: what a renderer would use instead of ffmip.

The peer is a small C++ program, ``oiio_texture.cpp`` beside this file,
compiled on first use against the system's OpenImageIO (Debian's
``libopenimageio-dev``, found with pkg-config) into ffmip's cache folder, one
binary per source, library version and compiler. Per scene it

1. writes the scene's level 0 into a tiled float ``.tx`` with OIIO's
   ``make_texture`` (the call ``maketx --filter box`` makes), whose pyramid
   is ffmip's level by level (tests/report/test_oiio_peer.py checks it)
   down to the first odd size, which OIIO halves rounding down and ffmip up
   (the notes say so for a texture that is not a power of two);
2. filters the scene's quads with each of :data:`MODES`: per pixel the
   centre and full pixel-to-pixel derivatives from the quad's edge
   mid-points (ffmip's own footprint rules), t = 1 - v (OIIO's t runs down
   the scanlines), the scene's wraps, one ``TextureSystem::texture`` call,
   with a texture cache that holds the whole texture;
3. times each mode on one thread: one untimed pass, then rounds of one timed
   pass per mode, each round followed by a pass of ffmip's trilinear on one
   thread, so the two are measured under the same machine load; medians.

bpy-free. Without pkg-config's OpenImageIO or a C++ compiler, :func:`results`
raises :class:`PeerUnavailable` saying what to install.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ... import api
from ...cache import default_cache_directory
from ..context import ModeResult, ModeSpec, ReportContext, Scene
from . import PeerUnavailable

FAMILY = "oiio"

SOURCE = Path(__file__).with_name("oiio_texture.cpp")
INSTALL_HINT = "apt-get install libopenimageio-dev"

#: Timed passes per mode and scene (after one untimed pass): full, quick.
FULL_REPEATS, QUICK_REPEATS = 5, 3


@dataclass(frozen=True)
class OIIOMode:
    """One TextureSystem configuration.

    label: the ModeSpec label on the page.
    harness: the harness's MODE word ("trilinear", "aniso<N>-<interp>").
    settings: the TextureOpt fields it sets, for the notes.
    """

    label: str
    harness: str
    settings: str

    @property
    def spec(self) -> ModeSpec:
        return ModeSpec(self.label, None, FAMILY)


#: The configurations the report runs: trilinear, and anisotropic with caps
#: 16 and 32, bilinear and smart-bicubic (OIIO's default TextureOpt is the
#: last: MipModeDefault is anisotropic, anisotropic = 32, InterpSmartBicubic).
MODES = (
    OIIOMode("OIIO trilinear", "trilinear", "mipmode=MipModeTrilinear interpmode=InterpBilinear"),
    OIIOMode("OIIO aniso 16 bilinear", "aniso16-bilinear",
             "mipmode=MipModeAniso anisotropic=16 interpmode=InterpBilinear"),
    OIIOMode("OIIO aniso 32 bilinear", "aniso32-bilinear",
             "mipmode=MipModeAniso anisotropic=32 interpmode=InterpBilinear"),
    OIIOMode("OIIO aniso 16 smart-bicubic", "aniso16-smartbicubic",
             "mipmode=MipModeAniso anisotropic=16 interpmode=InterpSmartBicubic"),
    OIIOMode("OIIO aniso 32 smart-bicubic", "aniso32-smartbicubic",
             "mipmode=MipModeAniso anisotropic=32 interpmode=InterpSmartBicubic (OIIO's default)"),
)

#: The ffmip mode timed in the same rounds as OIIO's, on one thread.
PAIRED = api.FilterOptions(mode="trilinear", threads=1)


# ---- The harness ---------------------------------------------------------------------------

_built: dict[str, Path] = {}
_scratch: tempfile.TemporaryDirectory | None = None


def _scratch_dir() -> Path:
    """A folder for this process's textures and transfer files, removed at exit."""
    global _scratch
    if _scratch is None:
        _scratch = tempfile.TemporaryDirectory(prefix="ffmip-oiio-")
        atexit.register(_scratch.cleanup)
    return Path(_scratch.name)


def _pkg_config(*args: str) -> str:
    """pkg-config's answer for OpenImageIO; PeerUnavailable where there is none."""
    if shutil.which("pkg-config") is None:
        raise PeerUnavailable(f"pkg-config not found, so OpenImageIO cannot be located: {INSTALL_HINT} pkg-config")
    run = subprocess.run(["pkg-config", *args, "OpenImageIO"], capture_output=True, text=True)
    if run.returncode != 0:
        raise PeerUnavailable(f"libopenimageio-dev not installed (pkg-config finds no OpenImageIO): {INSTALL_HINT}")
    return run.stdout.strip()


def harness() -> Path:
    """The compiled harness, built on first use into ffmip's cache folder
    (``<cache>/oiio/<key>/oiio_texture``, key: a hash of the source, the
    OpenImageIO version and flags, and the compiler's version; a temporary
    folder where the cache is memory-only).

    Raises:
        PeerUnavailable: no OpenImageIO development files, no C++ compiler, or
            the harness does not compile (the compiler's last words).
    """
    version = _pkg_config("--modversion")
    flags = _pkg_config("--cflags", "--libs").split()
    compiler = shutil.which(os.environ.get("CXX") or "c++") or shutil.which("g++")
    if not compiler:
        raise PeerUnavailable(f"no C++ compiler ({os.environ.get('CXX') or 'c++'}) to build the OpenImageIO harness: "
                              "apt-get install g++")
    compiler_version = subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout
    digest = hashlib.sha256("\0".join([SOURCE.read_text(), version, *flags, compiler_version]).encode())
    key = digest.hexdigest()[:16]
    if key in _built:
        return _built[key]
    root = default_cache_directory()
    folder = (root / "oiio" if root is not None else _scratch_dir() / "bin") / key
    binary = folder / "oiio_texture"
    if not binary.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        partial = folder / f"oiio_texture.{os.getpid()}.partial"
        cmd = [compiler, "-O2", "-std=c++17", str(SOURCE), "-o", str(partial), *flags]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            partial.unlink(missing_ok=True)
            tail = " | ".join((run.stderr or run.stdout).strip().splitlines()[-3:])
            raise PeerUnavailable(f"the OpenImageIO {version} harness did not compile: {tail}")
        os.replace(partial, binary)  # atomic: another process never runs a half-written binary
    _built[key] = binary
    return binary


def library() -> dict:
    """What the harness reports of the library it runs on: ``version`` (the
    loaded library's), ``header_version``, ``simd`` (what it was compiled
    for; Debian's: "sse2") and ``hw_simd`` (what this CPU has)."""
    run = subprocess.run([str(harness()), "info"], capture_output=True, text=True, check=True)
    return json.loads(run.stdout)


#: x86 vector extensions, narrowest first, for :func:`widest_simd`.
SIMD_ORDER = ("sse2", "sse3", "ssse3", "sse41", "sse42", "avx", "avx2", "avx512f")


def widest_simd(features: str) -> str:
    """The widest x86 vector extension in OIIO's comma-separated ``hw:simd``
    list ("sse2,...,avx2,avx512f,fma" -> "avx512f"); the list itself where
    it names none of :data:`SIMD_ORDER` (another architecture)."""
    have = set(features.split(","))
    known = [x for x in SIMD_ORDER if x in have]
    return known[-1] if known else features


def write_texture(mip: api.MipMap, path: str | os.PathLike) -> Path:
    """Writes ``mip``'s level 0 to ``path`` as OIIO's tiled float MIPmap
    (``make_texture``, box filter), rows flipped so that file scanline 0 is
    ffmip's top row (v = 1). Returns the path."""
    path = Path(path)
    texels = mip.level(0)
    h, w, c = texels.shape
    raw = path.with_suffix(".f32")
    np.ascontiguousarray(texels, np.float32).tofile(raw)
    try:
        _run_checked([str(harness()), "maketx", str(raw), str(h), str(w), str(c), str(path)])
    finally:
        raw.unlink(missing_ok=True)
    return path


def _run_checked(cmd: list[str]) -> None:
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"{Path(cmd[0]).name} {cmd[1]} failed: {run.stderr.strip()}")


_textures: dict[str, Path] = {}


def texture_for(mip: api.MipMap) -> Path:
    """The .tx of ``mip``, written once per process per texture content
    (scenes that share a texture share one file)."""
    texels = mip.level(0)
    key = hashlib.sha256(np.ascontiguousarray(texels).tobytes() + repr(texels.shape).encode()).hexdigest()[:16]
    if key not in _textures:
        _textures[key] = write_texture(mip, _scratch_dir() / f"{key}.tx")
    return _textures[key]


class Session:
    """One harness process serving one set of quads on one texture.

    Args:
        tx: the texture (:func:`write_texture`).
        quads: float64 (n, 4, 2) UV footprints.
        channels: the texture's channel count.
        wrap_u, wrap_v: ffmip wrap names (repeat, clamp, black, mirror).

    Use as a context manager; :meth:`colors` and :meth:`time` talk to it.
    """

    def __init__(self, tx: Path, quads: np.ndarray, channels: int, wrap_u: str, wrap_v: str):
        quads = np.ascontiguousarray(quads, np.float64)
        if quads.ndim != 3 or quads.shape[1:] != (4, 2):
            raise ValueError(f"quads must be (n, 4, 2), got {quads.shape}")
        self.n, self.channels = len(quads), channels
        self._folder = Path(tempfile.mkdtemp(prefix="session-", dir=_scratch_dir()))
        quads.tofile(self._folder / "quads.f64")
        # stderr to a file: a pipe nobody reads could fill and stall the harness.
        self._stderr = open(self._folder / "stderr.txt", "w+")
        self._proc = subprocess.Popen(
            [str(harness()), "serve", str(tx), str(self._folder / "quads.f64"), wrap_u, wrap_v],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr, text=True, bufsize=1)
        try:
            ready = self._answer()
            if ready != f"ready {self.n}":
                raise RuntimeError(f"oiio_texture serve: expected 'ready {self.n}', got {ready!r}")
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._proc.poll() is None:
            self._proc.stdin.close()
            self._proc.wait(timeout=60)
        self._proc.stdout.close()
        self._stderr.close()
        shutil.rmtree(self._folder, ignore_errors=True)

    def _answer(self, command: str | None = None) -> str:
        if command is not None:
            self._proc.stdin.write(command + "\n")
            self._proc.stdin.flush()
        line = self._proc.stdout.readline()
        if not line:
            self._proc.wait(timeout=60)
            self._stderr.seek(0)
            raise RuntimeError(f"oiio_texture ended (status {self._proc.returncode}): {self._stderr.read().strip()}")
        line = line.strip()
        if line.startswith("error:"):
            raise RuntimeError(f"oiio_texture {command!r}: {line}")
        return line

    def colors(self, mode: str) -> np.ndarray:
        """float32 (n, channels): every quad filtered with harness MODE ``mode``."""
        out = self._folder / "colors.f32"
        self._answer(f"colors {mode} {out}")
        return np.fromfile(out, np.float32).reshape(self.n, self.channels)

    def time(self, mode: str, repeats: int = 1) -> list[float]:
        """ns/pixel of ``repeats`` timed passes of ``mode`` on one thread; the
        first call for a mode makes one untimed pass first."""
        return [float(x) for x in self._answer(f"time {mode} {repeats}").split()]

    def stats(self) -> dict:
        """The texture cache's counts so far: ``tiles_created``,
        ``redundant_tiles`` (read again after an eviction) and ``bytes_read``."""
        return json.loads(self._answer("stats"))


# ---- The peer ----------------------------------------------------------------------------


def results(ctx: ReportContext, scene: Scene, modes: tuple[OIIOMode, ...] = MODES) -> list[ModeResult]:
    """Every configuration of ``modes`` on ``scene``, timed on one thread
    (medians of :data:`FULL_REPEATS` or :data:`QUICK_REPEATS` rounds; each
    round's OIIO passes are followed by one pass of :data:`PAIRED`, whose
    median the notes give beside OIIO's).

    Raises:
        PeerUnavailable: OpenImageIO's development files or a C++ compiler
            are missing (see :func:`harness`).

    A scene without pixels gives no results.
    """
    if scene.pixel_count == 0:
        return []
    info = library()
    ctx.progress(f"OpenImageIO {info['version']} TextureSystem on {scene.key}: {len(modes)} modes")
    repeats = QUICK_REPEATS if ctx.quick else FULL_REPEATS
    with Session(texture_for(scene.mip), scene.quads, scene.mip.channels, scene.mip.wrap_u, scene.mip.wrap_v) as s:
        colors = {m.label: s.colors(m.harness) for m in modes}
        api.filter(scene.mip, scene.quads, PAIRED)  # warm-up (the harness warms each mode itself)
        runs = {m.label: [] for m in modes}
        paired = []
        for _ in range(repeats):
            for m in modes:
                runs[m.label] += s.time(m.harness, 1)
            t0 = time.perf_counter()
            api.filter(scene.mip, scene.quads, PAIRED)
            paired.append((time.perf_counter() - t0) * 1e9 / max(scene.pixel_count, 1))
    ffmip_ns = statistics.median(paired)
    h, w = scene.mip.level_shape(0)
    pyramid = "pyramid by make_texture (maketx --filter box), ffmip's own"
    if h & (h - 1) or w & (w - 1):
        pyramid += (f" down to the first odd size: the texture is {w} x {h}, and below that OIIO's levels round "
                    "odd sizes down where ffmip's round up")
    out = []
    for m in modes:
        ns = statistics.median(runs[m.label])
        notes = (f"OpenImageIO {info['header_version']} TextureSystem, {m.settings}; library built for SIMD "
                 f"{info['simd']} only (this CPU has {widest_simd(info['hw_simd'])}); one thread, median of "
                 f"{repeats} passes after a warm-up; ffmip trilinear in the same rounds: {ffmip_ns:.1f} ns/pixel "
                 f"(OIIO {ns / ffmip_ns:.2f}x its time); {pyramid}")
        out.append(ModeResult(m.spec, colors[m.label], ns_per_pixel_1=ns, notes=notes))
    return out
