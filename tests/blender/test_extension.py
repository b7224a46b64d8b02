"""The extension zip (``./run package``): its manifest and contents.

The zip is the one ``$FFMIP_EXTENSION_ZIP`` names: ``./run test`` builds it
once with ``./run package`` (tools/package.py) and sets it for both pytest
runs; without it the zip's tests skip.
"""

from __future__ import annotations

import importlib.util
import os
import re
import tomllib
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _package_tool():
    spec = importlib.util.spec_from_file_location("ffmip_package_tool", REPO / "tools" / "package.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def extension_zip() -> Path:
    path = os.environ.get("FFMIP_EXTENSION_ZIP")
    if not path:
        pytest.skip("FFMIP_EXTENSION_ZIP is not set: ./run test builds the zip with ./run package and sets it")
    zip_path = Path(path)
    assert zip_path.is_file(), f"FFMIP_EXTENSION_ZIP={path} is not a file"
    return zip_path


def test_manifest_version_is_the_package_version():
    tool = _package_tool()
    assert tool.read_manifest()["version"] == tool.package_version()


def test_build_refuses_a_manifest_with_another_version(tmp_path, monkeypatch):
    tool = _package_tool()
    manifest = tmp_path / "blender_manifest.toml"
    manifest.write_text(tool.MANIFEST.read_text().replace(f'version = "{tool.package_version()}"', 'version = "9.9.9"'))
    monkeypatch.setattr(tool, "MANIFEST", manifest)
    with pytest.raises(tool.PackageError, match="9.9.9"):
        tool.read_manifest()


def test_runtime_requirements_leave_out_what_blender_bundles():
    tool = _package_tool()
    with open(REPO / "pyproject.toml", "rb") as f:
        listed = tomllib.load(f)["project"]["dependencies"]
    kept = tool.runtime_requirements()
    assert [tool.normalized_name(d) for d in kept] == [
        tool.normalized_name(d) for d in listed if tool.normalized_name(d) != "numpy"]
    assert tool.normalized_name("OpenImageIO>=3") == "openimageio"
    assert tool.normalized_name("zope.interface") == "zope-interface"


def test_zip_holds_the_stub_the_manifest_and_a_wheel_per_python(extension_zip):
    with zipfile.ZipFile(extension_zip) as z:
        names = set(z.namelist())
        manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
        stub = z.read("__init__.py")
    assert stub == (REPO / "addon" / "extension" / "__init__.py").read_bytes()
    assert manifest["id"] == "ffmip" and manifest["version"] == _package_tool().package_version()
    assert manifest["blender_version_min"] == "4.2.0"
    wheels = manifest["wheels"]
    assert sorted(w.removeprefix("./") for w in wheels) == sorted(n for n in names if n.startswith("wheels/"))
    ours = sorted(w for w in wheels if w.startswith("./wheels/ffmip-"))
    assert [re.search(r"-(cp3\d+)-\1-", w).group(1) for w in ours] == ["cp311", "cp313"]
    assert all(re.search(r"-manylinux_2_\d+_x86_64\.whl$", w) for w in ours), ours
    assert not [w for w in wheels if w.startswith("./wheels/numpy-")]
    required = {_package_tool().normalized_name(d) for d in _package_tool().runtime_requirements()}
    bundled = {_package_tool().normalized_name(w.removeprefix("./wheels/")) for w in wheels}
    assert required <= bundled
