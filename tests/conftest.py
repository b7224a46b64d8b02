"""Shared pytest set-up: the table cache goes to a fresh folder for the whole
session (never the user's cache), and hypothesis runs a modest, deadline-free
profile so the suite stays fast."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

try:
    from hypothesis import HealthCheck, settings

    settings.register_profile(
        "ffmip",
        max_examples=int(os.environ.get("FFMIP_HYPOTHESIS_EXAMPLES", "40")),
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )
    settings.load_profile("ffmip")
except ImportError:  # hypothesis tests skip themselves
    pass

# tests/unit's helpers (reference_impl) import by plain name.
sys.path.insert(0, str(Path(__file__).parent / "unit"))

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session", autouse=True)
def _isolated_table_cache(tmp_path_factory):
    ffmip = pytest.importorskip("ffmip")
    directory = tmp_path_factory.mktemp("ffmip-table-cache")
    ffmip.set_cache_directory(directory)
    yield directory
    ffmip.set_cache_directory(None)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: minutes-long (EEVEE on software OpenGL); run with -m slow or FFMIP_SLOW=1")


def pytest_collection_modifyitems(config, items):
    """Slow tests run only when asked for: ``-m slow`` (or an -m expression
    naming it) or FFMIP_SLOW=1."""
    if "slow" in (config.getoption("markexpr") or "") or os.environ.get("FFMIP_SLOW") == "1":
        return
    skip = pytest.mark.skip(reason="slow: run with -m slow or FFMIP_SLOW=1")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
