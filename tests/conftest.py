"""Shared pytest set-up: the table cache goes to a fresh folder for the whole
session (never the user's cache), hypothesis runs a modest, deadline-free
profile so the suite stays fast, and :func:`require` is how a test module asks
for an optional dependency (bpy, OpenImageIO, hypothesis)."""

from __future__ import annotations

import importlib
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
except ImportError:  # the property modules ask for hypothesis through require()
    pass

# tests/unit's helpers (reference_impl) import by plain name.
sys.path.insert(0, str(Path(__file__).parent / "unit"))

REPO = Path(__file__).resolve().parents[1]

#: Set to 1 by `./run test` (and so CI), where every optional dependency is
#: installed: a missing one is then a broken set-up, and its tests fail
#: instead of skipping.
REQUIRE_ENV = "FFMIP_REQUIRE_BPY"

INSTALL_HINTS = {"bpy": "pip install bpy", "OpenImageIO": "pip install openimageio",
                 "hypothesis": "pip install hypothesis", "openjd.cli": "pip install openjd-cli"}


def requiring() -> bool:
    """Whether FFMIP_REQUIRE_BPY asks for every optional dependency (any value but empty or 0)."""
    return os.environ.get(REQUIRE_ENV, "") not in ("", "0")


def unavailable(reason: str):
    """Skip the calling test (or, at import time, its whole module) for ``reason``;
    fail instead when :func:`requiring`. Never returns."""
    if requiring():
        pytest.fail(f"{reason} ({REQUIRE_ENV}=1: a skip here would hide a broken set-up)", pytrace=False)
    pytest.skip(reason, allow_module_level=True)


def require(name: str):
    """The module ``name``, imported; if it cannot be imported, :func:`unavailable`.

    Use it instead of ``pytest.importorskip``, at module level for a module whose
    every test needs ``name`` (``bpy = require("bpy")``) or inside one test."""
    try:
        return importlib.import_module(name)
    except ImportError as e:
        hint = INSTALL_HINTS.get(name)
        unavailable(f"needs the {name} module{': ' + hint if hint else ''} ({e})")


@pytest.fixture(scope="session", autouse=True)
def _isolated_table_cache(tmp_path_factory):
    import ffmip  # not optional: a missing build fails every test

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
