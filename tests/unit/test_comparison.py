"""ffmip.comparison: the heat palette, the A/B split and the sheet layout in numpy."""

import numpy as np
import pytest

from ffmip import comparison


def _grey(h, w, value):
    img = np.zeros((h, w, 4), np.float32)
    img[..., :3] = value
    img[..., 3] = 1
    return img


@pytest.mark.parametrize("diff, rgb", [
    (0.0, (0, 0, 0)),
    (1 / 60, (0.5, 0, 0)),      # t = 1/6: half-way to red
    (1 / 30, (1, 0, 0)),        # t = 1/3: red
    (1 / 20, (1, 0.5, 0)),      # t = 1/2: orange
    (2 / 30, (1, 1, 0)),        # t = 2/3: yellow
    (0.1, (1, 1, 1)),           # t = 1: white
    (5.0, (1, 1, 1)),           # clamped
])
def test_heat_palette_runs_black_red_yellow_white(diff, rgb):
    heat = comparison.heat_map(_grey(2, 3, 0.25 + diff), _grey(2, 3, 0.25), scale=10.0)
    np.testing.assert_allclose(heat[..., :3], np.broadcast_to(rgb, (2, 3, 3)), atol=1e-6)
    assert (heat[..., 3] == 1).all()


def test_heat_weighs_channels_by_luminance_and_ignores_sign():
    a = _grey(1, 1, 0.0)
    a[0, 0, :3] = (0.0, 0.01, 0.0)
    b = _grey(1, 1, 0.0)
    b[0, 0, :3] = (0.01, 0.0, 0.0)
    lum = 0.01 * (comparison.LUMINANCE[0] + comparison.LUMINANCE[1])
    heat = comparison.heat_map(a, b, scale=1.0)
    np.testing.assert_allclose(heat[0, 0, 0], 3 * lum, rtol=1e-6)
    np.testing.assert_array_equal(comparison.heat_map(b, a, 1.0), heat)


def test_split_takes_the_left_half_from_a():
    a, b = _grey(2, 5, 1.0), _grey(2, 5, 0.0)
    s = comparison.split_ab(a, b)
    assert (s[:, :2, :3] == 1).all() and (s[:, 2:, :3] == 0).all()
    with pytest.raises(ValueError, match="one shape"):
        comparison.split_ab(a, _grey(2, 4, 0.0))


def test_sheet_offsets_and_assembly_agree():
    layout = comparison.SheetLayout(width=4, height=3, columns=2)
    assert layout.size == (8, 6)
    # Translating a centred panel by the offset puts its centre at the cell's centre.
    assert layout.offset(0, 0) == (-2.0, 1.5) and layout.offset(1, 1) == (2.0, -1.5)
    tops = [_grey(3, 4, 0.2), _grey(3, 4, 0.4)]
    bottoms = [_grey(3, 4, 0.6), None]
    sheet = layout.assemble(tops, bottoms)
    assert sheet.shape == (6, 8, 4)
    # Row 0 of the array is the bottom: the heat maps' row.
    assert (sheet[:3, :4, 0] == np.float32(0.6)).all() and (sheet[:3, 4:] == 0).all()
    assert (sheet[3:, :4, 0] == np.float32(0.2)).all() and (sheet[3:, 4:, 0] == np.float32(0.4)).all()
