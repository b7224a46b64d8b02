"""Builds the Blender extension zip ``dist/ffmip-<version>.zip`` (``./run package``).

The zip holds the stub ``addon/extension/__init__.py`` (Blender imports it as
``bl_ext.<repo>.ffmip``), ``addon/blender_manifest.toml`` with its ``wheels``
filled in, and ``wheels/``: ffmip's own wheel for each given interpreter
(built by pip through scikit-build-core, then ``auditwheel repair``-ed to a
manylinux tag) and the wheels of every runtime dependency in pyproject.toml
that Blender does not bundle, for each of those Python versions; and, where
``./run report`` wrote ``docs/report``, that report's small files. Blender's own
packager, ``blender_ext.py`` from the bpy module, validates and zips it.

Standard library only; the interpreter running it needs ``auditwheel`` and
``patchelf`` (``./run package`` makes a venv for them), each ``--wheel-python``
scikit-build-core, pybind11, cmake and ninja (pip builds without isolation, in
``build/<wheel tag>`` like ``pip install .``), and ``--bpy-python`` the bpy
module. File times in the zip come from ``$SOURCE_DATE_EPOCH`` (default: the
time of the checked-out commit), so two builds of one commit on one toolchain
give the same bytes.

Usage: python tools/package.py --wheel-python PY3.11 --wheel-python PY3.13 --bpy-python PY [--out dist]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MANIFEST = REPO / "addon" / "blender_manifest.toml"
STUB = REPO / "addon" / "extension" / "__init__.py"
# The report (`./run report`), shipped where it exists so the add-on's Open Report opens it
# (addon/ui/operators/open_report.py looks for docs/report/index.html beside the stub).
REPORT = REPO / "docs" / "report"
REPORT_IN_ZIP = Path("docs", "report")
# Only the page, its figures and its data: files of these kinds up to this size each.
REPORT_SUFFIXES = frozenset({".html", ".md", ".png", ".json"})
REPORT_FILE_LIMIT = 512 * 1024

# Blender bundles numpy and ffmip must use that copy: a second numpy in the
# extension's site-packages would shadow it for every add-on.
BUNDLED_BY_BLENDER = frozenset({"numpy"})
# Dependency wheels are downloaded for the oldest glibc Blender 4.2 supports
# (its VFX Reference Platform, CY2024); pip also accepts the older manylinux tags.
DEPENDENCY_PLATFORM = "manylinux_2_28_x86_64"
WHEELS_LINE = re.compile(r"^wheels = \[\]$", re.MULTILINE)


class PackageError(RuntimeError):
    """A build step failed or the sources disagree (e.g. two versions)."""


def package_version() -> str:
    """The version in addon/_version.py (what pyproject.toml reads too)."""
    text = (REPO / "addon" / "_version.py").read_text()
    m = re.search(r'^__version__ = "([^"]+)"$', text, re.MULTILINE)
    if m is None:
        raise PackageError("addon/_version.py has no line __version__ = \"...\"")
    return m.group(1)


def read_manifest() -> dict:
    """addon/blender_manifest.toml, checked against the package version and
    for the ``wheels = []`` line the build fills in."""
    text = MANIFEST.read_text()
    manifest = tomllib.loads(text)
    version = package_version()
    if manifest.get("version") != version:
        raise PackageError(f"{MANIFEST} has version {manifest.get('version')!r} but "
                           f"addon/_version.py has {version!r}: make them the same")
    if len(WHEELS_LINE.findall(text)) != 1:
        raise PackageError(f"{MANIFEST} needs exactly one line 'wheels = []' for the build to fill in")
    return manifest


def normalized_name(requirement: str) -> str:
    """The PEP 503 name of a requirement or of a wheel file's distribution."""
    m = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement)
    if m is None:
        raise PackageError(f"cannot read a distribution name from {requirement!r}")
    return re.sub(r"[-_.]+", "-", m.group(1)).lower()


def runtime_requirements() -> list[str]:
    """pyproject.toml's ``dependencies`` less those Blender bundles."""
    with open(REPO / "pyproject.toml", "rb") as f:
        deps = tomllib.load(f)["project"].get("dependencies", [])
    return [d for d in deps if normalized_name(d) not in BUNDLED_BY_BLENDER]


def _run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    """Runs ``cmd``; its output goes to stderr, a failure raises PackageError with it."""
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kwargs)
    if proc.returncode != 0:
        raise PackageError(f"{' '.join(map(str, cmd))} failed with status {proc.returncode}:\n{proc.stdout}")
    return proc


def python_version(python: str) -> str:
    """'3.11' for a CPython 3.11 interpreter."""
    out = _run([python, "-c", "import sys; print(f'{sys.version_info[0]}.{sys.version_info[1]}')"]).stdout
    return out.strip()


def build_wheel(python: str, work: Path, env: dict) -> Path:
    """ffmip's wheel for ``python``, repaired to a manylinux tag, in ``work/wheels``."""
    raw = Path(tempfile.mkdtemp(dir=work, prefix="raw-"))
    _run([python, "-m", "pip", "wheel", "--no-build-isolation", "--no-deps", "--wheel-dir", str(raw), str(REPO)],
         env=env)
    (built,) = raw.glob("ffmip-*.whl")
    # patchelf is a console script beside this interpreter; auditwheel looks for it on PATH.
    tool_env = dict(env, PATH=f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}")
    before = set((work / "wheels").glob("ffmip-*.whl"))
    _run([sys.executable, "-m", "auditwheel", "repair", "--wheel-dir", str(work / "wheels"), str(built)], env=tool_env)
    (repaired,) = set((work / "wheels").glob("ffmip-*.whl")) - before
    return repaired


def download_dependencies(requirements: list[str], version: str, work: Path, env: dict) -> list[Path]:
    """The binary wheels of ``requirements`` and their dependencies for CPython
    ``version`` on Linux x86-64, less those Blender bundles, in ``work/wheels``."""
    if not requirements:
        return []
    dest = Path(tempfile.mkdtemp(dir=work, prefix="deps-"))
    tag = "cp" + version.replace(".", "")
    _run([sys.executable, "-m", "pip", "download", "--only-binary", ":all:", "--python-version", version,
          "--implementation", "cp", "--abi", tag, "--platform", DEPENDENCY_PLATFORM, "--dest", str(dest),
          *requirements], env=env)
    kept = []
    for wheel in sorted(dest.glob("*.whl")):
        if normalized_name(wheel.name.split("-")[0]) in BUNDLED_BY_BLENDER:
            continue
        target = work / "wheels" / wheel.name  # pure-Python wheels serve both versions: one copy
        if not target.exists():
            shutil.copy2(wheel, target)
        kept.append(target)
    return kept


def packager_path(bpy_python: str) -> Path:
    """Blender's extension packager, ``blender_ext.py``, from the bpy module of ``bpy_python``."""
    code = ("import os, bpy; print(os.path.join(bpy.utils.system_resource('SCRIPTS'), "
            "'addons_core', 'bl_pkg', 'cli', 'blender_ext.py'))")
    path = Path(_run([bpy_python, "-c", code]).stdout.strip().splitlines()[-1])
    if not path.is_file():
        raise PackageError(f"the bpy module of {bpy_python} has no extension packager at {path}")
    return path


def report_files(report: Path) -> list[Path]:
    """The files of the report folder ``report`` the zip ships (relative,
    sorted): none without an index.html; else its pages, figures and data
    of at most REPORT_FILE_LIMIT bytes each."""
    if not (report / "index.html").is_file():
        return []
    return sorted(p.relative_to(report) for p in report.rglob("*")
                  if p.is_file() and p.suffix in REPORT_SUFFIXES and p.stat().st_size <= REPORT_FILE_LIMIT)


def stage(stage_dir: Path, wheels: list[Path], epoch: int, report: Path = REPORT) -> None:
    """Lays out the extension's source folder: stub, manifest with ``wheels``,
    wheels/, and the report's files (:func:`report_files`) under docs/report/."""
    # Blender's packager zips in directory-listing order: create the files in one fixed order.
    wheels = sorted(wheels, key=lambda w: w.name)
    (stage_dir / "wheels").mkdir(parents=True)
    shutil.copyfile(STUB, stage_dir / "__init__.py")
    listed = ", ".join(f'"./wheels/{w.name}"' for w in wheels)
    text = WHEELS_LINE.sub(f"wheels = [{listed}]", MANIFEST.read_text())
    (stage_dir / "blender_manifest.toml").write_text(text)
    for w in wheels:
        shutil.copyfile(w, stage_dir / "wheels" / w.name)
    for rel in report_files(report):
        target = stage_dir / REPORT_IN_ZIP / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(report / rel, target)
    for path in [stage_dir, *stage_dir.rglob("*")]:
        path.chmod(0o755 if path.is_dir() else 0o644)
        os.utime(path, (epoch, epoch))


def source_date_epoch() -> int:
    """``$SOURCE_DATE_EPOCH``, else the checked-out commit's time, else 1980-01-01 (the zip format's first day)."""
    if "SOURCE_DATE_EPOCH" in os.environ:
        return int(os.environ["SOURCE_DATE_EPOCH"])
    proc = subprocess.run(["git", "-C", str(REPO), "log", "-1", "--format=%ct"], capture_output=True, text=True)
    return int(proc.stdout.strip()) if proc.returncode == 0 and proc.stdout.strip() else 315532800


def build(wheel_pythons: list[str], bpy_python: str, out: Path, log=print) -> Path:
    """Builds the extension zip into ``out`` and returns its path.

    ``wheel_pythons``: interpreters to build ffmip's wheel for (one per
    Python version; each with the build requirements installed);
    ``bpy_python``: an interpreter with the bpy module, whose packager is used.
    """
    manifest = read_manifest()
    versions = [python_version(p) for p in wheel_pythons]
    if len(set(versions)) != len(versions):
        raise PackageError(f"two --wheel-python interpreters of one Python version: {versions}")
    epoch = source_date_epoch()
    env = dict(os.environ, SOURCE_DATE_EPOCH=str(epoch))
    packager = packager_path(bpy_python)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ffmip-package-") as tmp:
        work = Path(tmp)
        (work / "wheels").mkdir()
        wheels: list[Path] = []
        for python, version in zip(wheel_pythons, versions):
            t0 = time.perf_counter()
            wheels.append(build_wheel(python, work, env))
            log(f"ffmip wheel for Python {version}: {wheels[-1].name} ({time.perf_counter() - t0:.1f} s)")
            t0 = time.perf_counter()
            deps = download_dependencies(runtime_requirements(), version, work, env)
            log(f"dependency wheels for Python {version}: {', '.join(d.name for d in deps) or 'none'} "
                f"({time.perf_counter() - t0:.1f} s)")
            wheels += [d for d in deps if d not in wheels]
        stage_dir = work / "stage"
        stage(stage_dir, wheels, epoch)
        # The packager needs only the standard library: run it with this interpreter.
        _run([sys.executable, str(packager), "validate", str(stage_dir)])
        zip_path = out / f"{manifest['id']}-{manifest['version']}.zip"
        _run([sys.executable, str(packager), "build", "--source-dir", str(stage_dir), "--output-dir", str(out)])
    if not zip_path.is_file():
        raise PackageError(f"Blender's packager did not write {zip_path}")
    return zip_path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wheel-python", action="append", required=True,
                        help="an interpreter to build ffmip's wheel for (repeat: one per Python version)")
    parser.add_argument("--bpy-python", required=True, help="an interpreter with the bpy module (for blender_ext.py)")
    parser.add_argument("--out", default=str(REPO / "dist"), help="output folder (default: dist/)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    log = lambda line: print(line, file=sys.stderr)  # noqa: E731 - stdout carries only the zip's path
    try:
        zip_path = build(args.wheel_python, args.bpy_python, Path(args.out).resolve(), log=log)
    except PackageError as e:
        print(f"package: error: {e}", file=sys.stderr)
        return 1
    log(f"{zip_path}: {zip_path.stat().st_size / 2**20:.1f} MiB, built in {time.perf_counter() - t0:.1f} s")
    print(zip_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
