"""The extension zip (``./run package``): its manifest and contents, and an
install through Blender's own extension system in bpy 4.2, 4.5 and 5.3.

The zip is the one ``$FFMIP_EXTENSION_ZIP`` names: ``./run test`` builds it
once with ``./run package`` (tools/package.py) and sets it for both pytest
runs; without it the zip's tests skip. Each install runs
``extension_probe.py`` in a bpy interpreter where ffmip is not pip-installed
(``$FFMIP_BPY42_PYTHON``, ``$FFMIP_BPY45_PYTHON``, ``$FFMIP_BPY53_PYTHON``,
set by ``./run test``), so ``import ffmip`` can only find the extension's copy.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import tomllib
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PROBE = Path(__file__).with_name("extension_probe.py")
BLENDERS = {"4.2": ("FFMIP_BPY42_PYTHON", "3.11"), "4.5": ("FFMIP_BPY45_PYTHON", "3.11"),
            "5.3": ("FFMIP_BPY53_PYTHON", "3.13")}


def _load_package_tool():
    spec = importlib.util.spec_from_file_location("ffmip_package_tool", REPO / "tools" / "package.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tool = _load_package_tool()  # tools/package.py, the build (standard library only)


@pytest.fixture(scope="session")
def extension_zip() -> Path:
    path = os.environ.get("FFMIP_EXTENSION_ZIP")
    if not path:
        pytest.skip("FFMIP_EXTENSION_ZIP is not set: ./run test builds the zip with ./run package and sets it")
    zip_path = Path(path)
    assert zip_path.is_file(), f"FFMIP_EXTENSION_ZIP={path} is not a file"
    return zip_path


def test_manifest_version_is_the_package_version():
    assert tool.read_manifest()["version"] == tool.package_version()


def test_build_refuses_a_manifest_with_another_version(tmp_path, monkeypatch):
    manifest = tmp_path / "blender_manifest.toml"
    manifest.write_text(tool.MANIFEST.read_text().replace(f'version = "{tool.package_version()}"', 'version = "9.9.9"'))
    monkeypatch.setattr(tool, "MANIFEST", manifest)
    with pytest.raises(tool.PackageError, match="9.9.9"):
        tool.read_manifest()


def test_runtime_requirements_leave_out_what_blender_bundles():
    with open(REPO / "pyproject.toml", "rb") as f:
        listed = tomllib.load(f)["project"]["dependencies"]
    kept = tool.runtime_requirements()
    assert [tool.normalized_name(d) for d in kept] == [
        tool.normalized_name(d) for d in listed if tool.normalized_name(d) != "numpy"]
    assert tool.normalized_name("OpenImageIO>=3") == "openimageio"
    assert tool.normalized_name("zope.interface") == "zope-interface"


def test_stage_ships_the_reports_small_files(tmp_path):
    report = tmp_path / "report"
    for name, size in (("index.html", 10), ("index.md", 10), ("figures/a.png", 100), ("data/a.json", 10),
                       ("figures/huge.png", tool.REPORT_FILE_LIMIT + 1), ("notes.txt", 10)):
        (report / name).parent.mkdir(parents=True, exist_ok=True)
        (report / name).write_bytes(b"x" * size)
    tool.stage(tmp_path / "stage", [], 0, report=report)
    shipped = tmp_path / "stage" / tool.REPORT_IN_ZIP
    assert sorted(str(p.relative_to(shipped)) for p in shipped.rglob("*") if p.is_file()) == [
        "data/a.json", "figures/a.png", "index.html", "index.md"]
    (report / "index.html").unlink()  # no page, no report
    tool.stage(tmp_path / "stage2", [], 0, report=report)
    assert not (tmp_path / "stage2" / "docs").exists()


def test_zip_holds_the_stub_the_manifest_and_a_wheel_per_python(extension_zip):
    with zipfile.ZipFile(extension_zip) as z:
        names = set(z.namelist())
        manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
        stub = z.read("__init__.py")
    assert stub == (REPO / "addon" / "extension" / "__init__.py").read_bytes()
    assert manifest["id"] == "ffmip" and manifest["version"] == tool.package_version()
    assert manifest["blender_version_min"] == "4.2.0"
    wheels = manifest["wheels"]
    assert sorted(w.removeprefix("./") for w in wheels) == sorted(n for n in names if n.startswith("wheels/"))
    ours = sorted(w for w in wheels if w.startswith("./wheels/ffmip-"))
    assert [re.search(r"-(cp3\d+)-\1-", w).group(1) for w in ours] == ["cp311", "cp313"]
    assert all(re.search(r"-manylinux_2_\d+_x86_64\.whl$", w) for w in ours), ours
    assert not [w for w in wheels if w.startswith("./wheels/numpy-")]
    required = {tool.normalized_name(d) for d in tool.runtime_requirements()}
    bundled = {tool.normalized_name(w.removeprefix("./wheels/").split("-")[0]) for w in wheels}
    assert required <= bundled


def _probe(python: str, zip_path: Path, tmp_path: Path) -> tuple[dict, str]:
    env = dict(os.environ, FFMIP_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("PYTHONPATH", None)
    distributions = [tool.normalized_name(d) for d in tool.runtime_requirements()]
    proc = subprocess.run([python, str(PROBE), str(zip_path), str(tmp_path / "user"), str(tmp_path / "bake"),
                           *distributions],
                          capture_output=True, text=True, timeout=900, env=env, cwd=tmp_path)
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, output[-6000:]
    (line,) = [ln for ln in proc.stdout.splitlines() if ln.startswith("PROBE ")]
    return json.loads(line.removeprefix("PROBE ")), output


@pytest.mark.parametrize("blender", sorted(BLENDERS))
def test_extension_installs_bakes_and_uninstalls(blender, extension_zip, tmp_path, record_property):
    variable, python_version = BLENDERS[blender]
    python = os.environ.get(variable)
    if not python:
        pytest.skip(f"{variable} is not set: ./run test sets it to a bpy {blender} venv without ffmip")
    facts, output = _probe(python, extension_zip, tmp_path)
    record_property("install_s", facts["install_s"])
    assert facts["blender"].startswith(blender + ".") and facts["python"].startswith(python_version + ".")

    local = (tmp_path / "user" / "extensions" / ".local").resolve()
    assert Path(facts["ffmip_file"]).resolve().is_relative_to(local), facts["ffmip_file"]
    assert facts["enabled"] and facts["ffmip_version"] == tool.package_version()
    for name, where in facts["distributions"].items():
        assert Path(where).resolve().is_relative_to(local), (name, where)

    assert facts["bake_result"] == ["FINISHED"]
    modes = sorted(p.name for p in (tmp_path / "bake").iterdir())
    assert modes == ["ffm", "trilinear"]
    for mode in modes:
        written = sorted(p.name for p in (tmp_path / "bake" / mode).iterdir())
        assert written == ["frame_0001.exr", "frame_0001.png", "stats.json"], (mode, written)
        stats = json.loads((tmp_path / "bake" / mode / "stats.json").read_text())
        assert stats["frames"][0]["pixels_filtered"] > 0, stats["frames"][0]

    # ffm's weighting tables are cached in the extension's own user folder.
    assert Path(facts["cache_dir"]).resolve().is_relative_to((tmp_path / "user" / "extensions" / ".user").resolve())
    assert [f for f in facts["cache_files"] if f.endswith(".table")], facts["cache_files"]

    assert facts["registered_before"] == [] and facts["registered_after"] == []
    assert {"Scene.ffmip", "WindowManager.ffmip_progress", "FFMIP_OT_bake"} <= set(facts["registered_enabled"])
    assert not facts["enabled_after_disable"] and not facts["installed_after_uninstall"]
    # probe_cli_command ran once while enabled (a duplicate) and once after uninstalling (none).
    assert output.count('registered duplicate command "ffmip"') == 1, output[-3000:]
