"""conftest.require(): an optional dependency that is missing skips its tests,
or fails them under FFMIP_REQUIRE_BPY=1 (which `./run test` sets); and every
test module asks through it, never through a bare importorskip."""

from __future__ import annotations

import re

import pytest

import conftest
from conftest import REQUIRE_ENV, require, unavailable

MISSING = "ffmip_tests_no_such_module"


def _outcome(call, *args):
    """The skip or failure that ``call(*args)`` raises, caught either way: a
    test must not itself skip where it expects a failure."""
    try:
        call(*args)
    except (pytest.skip.Exception, pytest.fail.Exception) as e:
        return e
    raise AssertionError(f"{call.__name__}{args} neither skipped nor failed")


def test_an_installed_module_is_returned(monkeypatch):
    import json

    for value in ("", "1"):
        monkeypatch.setenv(REQUIRE_ENV, value)
        assert require("json") is json


@pytest.mark.parametrize("value", [None, "", "0"])
def test_a_missing_module_skips_unless_required(monkeypatch, value):
    if value is None:
        monkeypatch.delenv(REQUIRE_ENV, raising=False)
    else:
        monkeypatch.setenv(REQUIRE_ENV, value)
    e = _outcome(require, MISSING)
    assert isinstance(e, pytest.skip.Exception) and f"needs the {MISSING} module" in e.msg, e


@pytest.mark.parametrize("value", ["1", "yes"])
def test_a_missing_module_fails_when_required(monkeypatch, value):
    monkeypatch.setenv(REQUIRE_ENV, value)
    e = _outcome(require, MISSING)
    assert isinstance(e, pytest.fail.Exception) and re.search(f"needs the {MISSING} module.*{REQUIRE_ENV}=1", e.msg), e
    e = _outcome(unavailable, "no such interpreter")
    assert isinstance(e, pytest.fail.Exception) and "no such interpreter" in e.msg, e


def test_the_install_hint_names_the_package(monkeypatch):
    monkeypatch.delenv(REQUIRE_ENV, raising=False)
    monkeypatch.setitem(conftest.INSTALL_HINTS, MISSING, "pip install something")
    e = _outcome(require, MISSING)
    assert isinstance(e, pytest.skip.Exception) and "pip install something" in e.msg, e


def test_run_test_requires_every_optional_dependency(repo_root):
    case = re.search(r"\n    test\)\n(.*?)\n        ;;", (repo_root / "run").read_text(), re.S)
    assert case and re.search(rf"^\s*export {REQUIRE_ENV}=1\b", case.group(1), re.M), "./run test must set it"


def test_no_test_module_skips_by_itself(repo_root):
    """pytest.importorskip would skip even under FFMIP_REQUIRE_BPY=1."""
    offenders = [str(p.relative_to(repo_root)) for p in sorted((repo_root / "tests").rglob("*.py"))
                 if re.search(r"\bimportorskip\s*\(", p.read_text())]
    assert not offenders, offenders
