"""The core still builds for aarch64 (issue 16): CMake with Debian's cross
compiler (g++-aarch64-linux-gnu, which `./run test` installs as root) builds
_native for ARM, with the baseline kernel copy alone."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from conftest import REPO, unavailable

CXX = "aarch64-linux-gnu-g++"
EM_AARCH64 = 183  # ELF e_machine


def _tool(name: str) -> str:
    path = shutil.which(name)
    if not path:
        unavailable(f"needs {name} (Debian's g++-aarch64-linux-gnu)")
    return path


def test_native_builds_for_aarch64(tmp_path: Path):
    cxx = _tool(CXX)
    import pybind11
    build = tmp_path / "build"
    configure = [
        "cmake", "-G", "Ninja", "-S", str(REPO), "-B", str(build), "-DCMAKE_SYSTEM_NAME=Linux",
        "-DCMAKE_SYSTEM_PROCESSOR=aarch64", f"-DCMAKE_CXX_COMPILER={cxx}", f"-DPython_EXECUTABLE={sys.executable}",
        f"-DPython_INCLUDE_DIR={sysconfig.get_paths()['include']}", f"-Dpybind11_DIR={pybind11.get_cmake_dir()}",
    ]
    # The venv's cmake and ninja (pip's) where it has them.
    env = {**os.environ, "PATH": os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])}
    for cmd in (configure, ["cmake", "--build", str(build)]):
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env)
        assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-4000:]
    (module,) = build.glob("_native*.so")
    header = module.read_bytes()[:20]
    assert header[:4] == b"\x7fELF" and int.from_bytes(header[18:20], "little") == EM_AARCH64
    # The module is stripped: the kernel copies show as CMake's object libraries.
    copies = sorted(p.name for p in (build / "CMakeFiles").glob("ffmip_kernels_*.dir"))
    assert copies == ["ffmip_kernels_baseline.dir"]
