"""Wrap.mirror (Blender's Image Texture MIRROR extension) against a numpy
reference: a texture under mirror wrap filters as the texture tiled with its
mirror images (period 2 W x 2 H) does under repeat wrap, in every mode.

The tile spans UV [0, 1]^2 as 2 W x 2 H texels, so a footprint u maps to u / 2
there: the same texel coordinates to the bit, and (for even sizes) the same
pyramid levels below the top."""

import numpy as np
import pytest

from ffmip import _native

W = _native.Wrap
MODES = tuple(_native.Mode.__members__)


def mirror_tile(texels: np.ndarray) -> np.ndarray:
    """(H, W, C) -> (2H, 2W, C): the texture and its mirror images about its
    right and top edges, one period of mirror wrap."""
    row = np.concatenate([texels, texels[:, ::-1]], axis=1)
    return np.ascontiguousarray(np.concatenate([row, row[::-1]], axis=0))


def quads(rng, n: int, size: float, spread: float) -> np.ndarray:
    """n parallelogram footprints (n, 4, 2) with edges up to `size` in UV,
    centred in [-spread, 1 + spread]^2: across edges and several periods."""
    c = rng.uniform(-spread, 1 + spread, (n, 1, 2))
    a = rng.uniform(-size, size, (n, 1, 2))
    b = rng.uniform(-size, size, (n, 1, 2))
    corners = np.stack([-a - b, a - b, a + b, b - a], axis=1)[:, :, 0, :] * 0.5
    return c + corners


def run(mip, q, mode: str):
    opt = _native.FilterOptions()
    opt.mode = getattr(_native.Mode, mode)
    opt.threads = 1
    return _native.filter(mip, q, opt)


@pytest.fixture(scope="module")
def textures():
    rng = np.random.default_rng(14)
    tex = rng.random((32, 64, 3), dtype=np.float32)
    return (
        _native.MipMap(tex, W.mirror, W.mirror),
        _native.MipMap(mirror_tile(tex), W.repeat, W.repeat),
    )


def test_wrap_index_reads_mirror_images():
    """Nearest at level 0 reads texel i of row j at u = (i + 0.5) / w, and
    its mirror image one and two periods away."""
    tex = np.arange(4 * 3, dtype=np.float32).reshape(3, 4, 1)  # H = 3, W = 4
    mip = _native.MipMap(tex, W.mirror, W.mirror)
    cols = np.arange(-8, 12)  # two periods of 2 W on each side of the texture
    rows = np.arange(-6, 9)
    jj, ii = np.meshgrid(rows, cols, indexing="ij")
    centre = np.stack([(ii + 0.5) / 4, (jj + 0.5) / 3], axis=-1).reshape(-1, 1, 2)
    q = centre + np.array([[-1e-3, -1e-3], [1e-3, -1e-3], [1e-3, 1e-3], [-1e-3, 1e-3]])
    got = run(mip, q, "nearest")[0].reshape(jj.shape)

    def mirror(i, n):
        i = np.mod(i, 2 * n)
        return np.where(i < n, i, 2 * n - 1 - i)

    expected = tex[mirror(jj, 3), mirror(ii, 4), 0]
    np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("mode", MODES)
def test_mirror_filters_as_the_mirrored_tile_under_repeat(textures, mode):
    mirror, tile = textures
    rng = np.random.default_rng(MODES.index(mode))
    # Up to about six texels a side: FFM, EWA and trilinear stay well below the
    # top levels, where the tile has one level more.
    q = quads(rng, 3000, 0.1, 2.0)
    a, b = run(mirror, q, mode), run(tile, q / 2, mode)
    np.testing.assert_allclose(a[0], b[0], rtol=1e-5, atol=1e-6, err_msg=mode)
    np.testing.assert_array_equal(a[1], b[1], err_msg=mode)  # levels
    np.testing.assert_array_equal(a[3], b[3], err_msg=mode)  # paths


@pytest.mark.parametrize("mode", ["reference", "supersample", "bilinear", "nearest"])
def test_level0_modes_over_many_periods(textures, mode):
    """Footprints a few periods wide: the reference's row sums run over whole
    mirror periods and the halves that run a row backwards."""
    mirror, tile = textures
    rng = np.random.default_rng(7)
    q = quads(rng, 400, 5.0, 3.0)
    a, b = run(mirror, q, mode), run(tile, q / 2, mode)
    np.testing.assert_allclose(a[0], b[0], rtol=1e-5, atol=1e-5, err_msg=mode)


def test_other_wraps_differ_from_mirror(textures):
    """The test above can fail: repeat on the same texture is not mirror."""
    mirror, _ = textures
    tex = mirror.level(0)
    repeat = _native.MipMap(tex, W.repeat, W.repeat)
    q = quads(np.random.default_rng(3), 500, 0.05, 1.0)
    assert not np.allclose(run(mirror, q, "bilinear")[0], run(repeat, q, "bilinear")[0])
