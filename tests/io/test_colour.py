"""Colour through OCIO (ffmip.io.colour): the built-in and Blender
configurations, checked against formulas and matrices written down
independently of OCIO."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from ffmip.io import ColourConfig, ColourError


def iec_srgb_decode(v):
    """IEC 61966-2-1's sRGB decoding, in float64."""
    v = np.asarray(v, np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def iec_srgb_encode(x):
    """IEC 61966-2-1's sRGB encoding of [0, 1], in float64."""
    x = np.asarray(x, np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


# ITU-R BT.2087: linear Rec.2020 -> linear Rec.709 (both D65).
REC2020_TO_REC709 = np.array([[1.6605, -0.5876, -0.0728],
                              [-0.1246, 1.1329, -0.0083],
                              [-0.0182, -0.1006, 1.1187]])


def assert_decodes_srgb(got, encoded):
    """``got`` is the sRGB decoding of the byte values ``encoded`` (in
    [0, 1]), each within 1 % of the 8-bit step there: OCIO's fast pow against
    the exact formula (the measured worst is 0.3 %)."""
    levels = iec_srgb_decode(np.arange(257) / 255)
    b = np.round(np.asarray(encoded, np.float64) * 255).astype(int)
    assert np.all(np.abs(got - levels[b]) <= 0.01 * (levels[b + 1] - levels[b]))


def _bytes_ramp():
    v = np.arange(256, dtype=np.float32) / 255
    return np.stack([v, v[::-1], np.roll(v, 85)], -1).reshape(16, 16, 3)


def blender_config_path() -> Path | None:
    """The config.ocio inside the installed bpy package, found without
    importing bpy (so these tests stay bpy-free)."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        return None
    found = sorted(Path(spec.submodule_search_locations[0]).glob("*/datafiles/colormanagement/config.ocio"))
    return found[0] if found else None


def test_builtin_config_decodes_to_linear_rec709():
    c = ColourConfig()
    assert c.path == "ocio://default" and c.scene_linear == "Linear Rec.709 (sRGB)"
    assert c.resolve("sRGB") in c.names


def test_srgb_matches_the_iec_formula():
    rgb = _bytes_ramp()
    got = ColourConfig().to_scene_linear(rgb, "sRGB")
    assert got.dtype == np.float32 and got.shape == rgb.shape
    assert_decodes_srgb(got, rgb)
    back = ColourConfig().from_scene_linear(got, "sRGB")
    assert np.abs(back - rgb).max() < 1e-4


def test_linear_rec2020_matches_bt2087():
    rgb = np.random.default_rng(0).uniform(0, 2, (4, 5, 3)).astype(np.float32)
    got = ColourConfig().to_scene_linear(rgb, "Linear Rec.2020")
    assert np.abs(got - rgb @ REC2020_TO_REC709.T).max() < 2e-3  # BT.2087 rounds to 4 decimals


def test_same_space_is_a_copy():
    c = ColourConfig()
    rgb = _bytes_ramp()
    out = c.to_scene_linear(rgb, c.scene_linear)
    assert np.array_equal(out, rgb) and out is not rgb


def test_bad_input_is_refused(tmp_path):
    c = ColourConfig()
    with pytest.raises(ColourError, match="'Nonsense' is not in the OCIO configuration"):
        c.to_scene_linear(_bytes_ramp(), "Nonsense")
    with pytest.raises(ValueError, match=r"rgb must be \(H, W, 3\)"):
        c.to_scene_linear(np.zeros((2, 2, 4), np.float32), "sRGB")
    with pytest.raises(ColourError, match="no OCIO configuration file"):
        ColourConfig(tmp_path / "missing.ocio")
    future = tmp_path / "future.ocio"
    future.write_text("ocio_profile_version: 9\nroles:\n  scene_linear: lin\ncolorspaces:\n  - !<ColorSpace>\n"
                      "    name: lin\n")
    with pytest.raises(ColourError, match="cannot load"):
        ColourConfig(future)


def test_blender_config_from_the_bpy_package():
    """Blender's shipped config loads and decodes its own spaces (bpy 4.5's
    with OCIO 2.4 or 2.5; bpy 5.3's needs OCIO 2.5, i.e. OpenImageIO 3.1+)."""
    path = blender_config_path()
    if path is None:
        pytest.skip("the bpy package is not installed")
    c = ColourConfig(path)
    assert c.scene_linear == "Linear Rec.709"
    rgb = _bytes_ramp()
    assert np.array_equal(c.to_scene_linear(rgb, "Non-Color"), rgb)
    direct = oiio.ImageBufAlgo.colorconvert(oiio.ImageBuf(rgb), "ACEScg", "scene_linear", False, "", "", str(path))
    assert np.array_equal(c.to_scene_linear(rgb, "ACEScg"), direct.get_pixels(oiio.FLOAT))
    assert_decodes_srgb(c.to_scene_linear(rgb, "sRGB"), rgb)


def test_builtin_config_ignores_the_ocio_variable(tmp_path):
    """A decoy $OCIO config whose sRGB is the identity must not change what
    the built-in config gives (OpenImageIO's shared default follows $OCIO)."""
    decoy = tmp_path / "decoy.ocio"
    decoy.write_text("ocio_profile_version: 2\nroles:\n  scene_linear: Linear Rec.709 (sRGB)\n"
                     "  default: Linear Rec.709 (sRGB)\ncolorspaces:\n"
                     "  - !<ColorSpace>\n    name: Linear Rec.709 (sRGB)\n"
                     "  - !<ColorSpace>\n    name: sRGB Encoded Rec.709 (sRGB)\n    aliases: [sRGB]\n")
    code = ("import numpy as np\nfrom ffmip.io import ColourConfig\n"
            "x = np.full((1, 1, 3), 0.5, np.float32)\n"
            "print(float(ColourConfig().to_scene_linear(x, 'sRGB')[0, 0, 0]))\n")
    env = dict(os.environ, OCIO=str(decoy))
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert float(run.stdout) == pytest.approx(float(iec_srgb_decode(0.5)), rel=1e-4)
