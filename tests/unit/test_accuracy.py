"""Accuracy against the exact reference (not the benchmark): every target of
``targets.toml`` marked ``tested`` holds on the grazing plane's minified
pixels of a photograph-like texture. The benchmark reports the same targets on
every set (benchmarks/filter_modes.py, docs/performance.md)."""

from __future__ import annotations

import pytest

import ffmip
from ffmip import metrics, synthetic

TESTED = [t for t in metrics.targets() if t.tested]


@pytest.fixture(scope="module")
def plane_rmse():
    """rmse(config): RMSE against reference of one config, computed once."""
    mip = ffmip.MipMap(synthetic.value_noise(512))
    quads, mask = synthetic.plane_view()
    q = quads[mask]
    q = q[metrics.minified(mip, q)]
    assert len(q) > 50_000
    ref = ffmip.filter(mip, q, mode="reference").colors
    cache = {}

    def rmse(config, measure="rmse"):
        assert measure == "rmse"
        key = tuple(sorted(config.items()))
        if key not in cache:
            options = {k: v for k, v in config.items() if k != "mode"}
            cache[key] = metrics.rmse(ffmip.filter(mip, q, mode=config["mode"], **options).colors, ref)
        return cache[key]

    return rmse


def test_some_accuracy_targets_are_tested():
    assert TESTED and all(t.measure == "rmse" for t in TESTED)


@pytest.mark.parametrize("target", TESTED, ids=[t.id for t in TESTED])
def test_accuracy_target_holds_on_the_grazing_plane(plane_rmse, target):
    value = target.value(plane_rmse)
    assert target.holds(value), f"{target.text}: {value:.4f}, needs {target.bound()}"
