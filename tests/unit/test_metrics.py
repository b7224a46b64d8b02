"""ffmip.metrics: the error measure, the minified-pixel rule and the targets file."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ffmip
from ffmip import metrics, synthetic


def test_rmse_compares_colour_channels_in_float64_over_the_mask():
    a = np.zeros((2, 3, 4), np.float32)
    b = np.zeros_like(a)
    b[0, 0, :3] = [3, 0, 0]      # masked in
    b[1, 2, :3] = 100            # masked out
    b[..., 3] = 7                # alpha never counts
    mask = np.zeros((2, 3), bool)
    mask[0, :2] = True
    assert metrics.rmse(a, b, mask) == pytest.approx(math.sqrt(9 / 6))
    assert metrics.rmse(a[..., :1], b[..., :1]) == pytest.approx(math.sqrt((9 + 100**2) / 6))
    big = np.full((1, 3), 1e4, np.float32)
    assert metrics.rmse(big + np.float32(1e-3), big) == pytest.approx(1e-3, rel=0.05)


def test_rmse_without_pixels_is_nan_and_bad_shapes_raise():
    a = np.zeros((4, 3))
    assert math.isnan(metrics.rmse(a, a, np.zeros(4, bool)))
    with pytest.raises(ValueError, match="same shape"):
        metrics.rmse(a, np.zeros((4, 4)))
    with pytest.raises(ValueError, match="mask"):
        metrics.rmse(a, a, np.ones(3, bool))
    with pytest.raises(ValueError, match="mask"):
        metrics.rmse(a, a, np.ones(4))


def test_minified_is_trilinear_above_level_zero():
    mip = ffmip.MipMap(synthetic.value_noise(64))
    quads = synthetic.standard_sets(64, n=300)["aniso_16"]
    small = np.array([[0.5, 0.5], [0.5 + 1 / 256, 0.5], [0.5 + 1 / 256, 0.5 + 1 / 256], [0.5, 0.5 + 1 / 256]])
    quads = np.concatenate([quads, small[None]])
    m = metrics.minified(mip, quads)
    assert m.dtype == bool and m.shape == (len(quads),)
    np.testing.assert_array_equal(m, ffmip.filter(mip, quads, "trilinear").level > 0)
    assert m.any() and not m[-1]
    assert metrics.minified(mip, quads.reshape(-1, 1, 4, 2)).shape == (len(quads), 1)


def test_ratio():
    assert metrics.ratio(3.0, 2.0) == 1.5
    assert math.isnan(metrics.ratio(1.0, 0.0))


def test_targets_file_names_known_modes_measures_and_benchmarks():
    targets = metrics.targets()
    assert len({t.id for t in targets}) == len(targets)
    for t in targets:
        for spec in (t.config, t.against):
            if spec is not None:
                assert spec["mode"] in ffmip.MODES, t.id
        assert t.benchmark in ("filter_modes", "footprints_blender"), t.id
        assert (t.config is None) == (t.benchmark != "filter_modes"), t.id


@pytest.mark.parametrize(
    "bounds, holding, failing",
    [({"below": 1.0}, [0.99], [1.0, math.nan]),
     ({"at_most": 0.75}, [0.75, 0.1], [0.7501]),
     ({"at_least": 0.95, "at_most": 1.05}, [0.95, 1.0, 1.05], [0.94, 1.06])],
)
def test_target_bounds(bounds, holding, failing):
    t = metrics.Target(id="t", source="project", text="t", measure="rmse", config={"mode": "ffm"}, **bounds)
    assert all(t.holds(v) for v in holding)
    assert not any(t.holds(v) for v in failing)


def test_target_value_is_a_ratio_of_two_measurements_when_against_is_given():
    values = {"ffm": 2.0, "trilinear": 4.0}
    measure_of = lambda spec, measure: values[spec["mode"]]  # noqa: E731
    t = metrics.Target(id="t", source="project", text="t", measure="rmse", config={"mode": "ffm"},
                       against={"mode": "trilinear"}, at_most=1)
    assert t.value(measure_of) == 0.5
    assert metrics.Target(id="t", source="project", text="t", measure="rmse", config={"mode": "ffm"},
                          at_most=1).value(measure_of) == 2.0


def test_bad_targets_are_refused(tmp_path):
    with pytest.raises(ValueError, match="measure"):
        metrics.Target(id="t", source="project", text="t", measure="speed", config={"mode": "ffm"}, at_most=1)
    with pytest.raises(ValueError, match="no bound"):
        metrics.Target(id="t", source="project", text="t", measure="rmse", config={"mode": "ffm"})
    with pytest.raises(ValueError, match="need a mode"):
        metrics.Target(id="t", source="project", text="t", measure="rmse", config={"M": 16}, at_most=1)
    entry = '[[target]]\nid = "a"\nsource = "project"\ntext = "t"\nmeasure = "rmse"\nat_most = 1\n'
    path = tmp_path / "targets.toml"
    path.write_text(entry + entry)
    with pytest.raises(ValueError, match="duplicate"):
        metrics.targets(path)
