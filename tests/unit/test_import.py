"""Importing ffmip has no side effects: no file or folder is created, the
umask is neither read nor set, and the table cache folder is chosen only when
the first table is needed, so an extension can set its own first."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

# Records every os.umask call, then imports the whole bpy-free package.
IMPORT = """
import os, sys, json
calls = []
real_umask = os.umask
os.umask = lambda mask: calls.append(mask) or real_umask(mask)
import ffmip, ffmip.api, ffmip.cache, ffmip.options, ffmip.errors, ffmip.tables, ffmip.workers, ffmip.synthetic
os.umask = real_umask
print(json.dumps({"umask_calls": calls}))
"""

FILTER = """
import numpy as np
mip = ffmip.MipMap(np.zeros((16, 16, 1), np.float32))
ffmip.filter(mip, np.array([[[0.1, 0.1], [0.6, 0.15], [0.62, 0.3], [0.1, 0.28]]]), "ffm", M=8)
"""


def _run(code: str, tmp_path, **env_extra):
    home = tmp_path / "home"
    home.mkdir(exist_ok=True)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("XDG_", "FFMIP_CACHE_DIR"))}
    env.update(HOME=str(home), XDG_CACHE_HOME=str(tmp_path / "xdg-cache"), PYTHONDONTWRITEBYTECODE="1",
               **env_extra)
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def _files(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def test_import_touches_no_file_and_not_the_umask(tmp_path):
    out = _run(IMPORT, tmp_path)
    assert json.loads(out.splitlines()[-1]) == {"umask_calls": []}
    assert _files(tmp_path) == ["home"]


def test_the_first_table_uses_the_platform_cache_folder(tmp_path):
    _run(IMPORT + FILTER, tmp_path)
    made = _files(tmp_path / "xdg-cache")
    assert made[0] == "ffmip" and len(made) == 2 and made[1].startswith("ffmip/") and made[1].endswith(".table")


def test_a_folder_set_before_the_first_table_is_the_one_used(tmp_path):
    mine = tmp_path / "mine"
    _run(IMPORT + f"ffmip.set_cache_directory({str(mine)!r})\n" + FILTER, tmp_path)
    assert not (tmp_path / "xdg-cache").exists()
    assert len(list(mine.iterdir())) == 1
    memory_only = tmp_path / "memory-only"
    memory_only.mkdir()
    _run(IMPORT + "ffmip.set_cache_directory(None)\n" + FILTER, memory_only)
    assert _files(memory_only) == ["home"]


def test_ffmip_cache_dir_overrides_the_platform_folder(tmp_path):
    _run(IMPORT + FILTER, tmp_path, FFMIP_CACHE_DIR=str(tmp_path / "env"))
    assert not (tmp_path / "xdg-cache").exists() and len(list((tmp_path / "env").iterdir())) == 1
    empty = tmp_path / "empty"
    empty.mkdir()
    _run(IMPORT + FILTER, empty, FFMIP_CACHE_DIR="")  # set but empty: memory only, not the working folder
    assert _files(empty) == ["home"]


def test_set_cache_directory_arguments(tmp_path):
    import ffmip

    afile = tmp_path / "a-file"
    afile.write_bytes(b"")
    with pytest.raises(ffmip.CacheDirectoryError, match="is a file"):
        ffmip.set_cache_directory(afile)
    with pytest.raises(ffmip.OptionTypeError, match="directory"):
        ffmip.set_cache_directory(3)
