"""The table cache under misuse and attack: tables freed while filters run,
and a cache folder someone else can write (a FIFO, links, a directory planted
where a table goes), and relative cache folders. Each case that could crash or
hang runs in a subprocess with a timeout, so that it fails the test instead of
killing or stalling pytest."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ffmip

from test_table_cache import QUAD, TABLE, _run, cache_dir, mip  # noqa: F401 (cache_dir, mip: fixtures)

UNIT = Path(__file__).resolve().parent


def _python(code: str, timeout: float, cwd=None, **env_extra) -> subprocess.CompletedProcess:
    """Runs ``code`` in a fresh interpreter that imports tests/unit's helpers;
    a crash or a hang (past ``timeout`` seconds) fails the calling test."""
    env = dict(os.environ, **env_extra)
    try:
        run = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {str(UNIT)!r})\n" + code],
                             cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"hung: no result within {timeout} s; stderr: {(e.stderr or b'')[-2000:]!r}")
    assert run.returncode == 0, f"exit status {run.returncode}; stderr: {run.stderr[-2000:]}"
    return run


def _last_json(run: subprocess.CompletedProcess) -> dict:
    return json.loads(run.stdout.splitlines()[-1])


# ---- Freeing tables while filters run ------------------------------------------------

CLEAR_WHILE_FILTERING = """
import json, threading, numpy as np, ffmip
from helpers import parallelograms, random_texture
ffmip.set_cache_directory(None)  # memory only: every clear makes the next batch build again
mip = ffmip.MipMap(random_texture(128, 128, 3))
quads = parallelograms(800, 128, 128, size=(2, 40), aspect=(1, 16))
# (M = 64 integer is left out: its five tables take a second to build, each batch)
cases = [dict(mode="ffm", M=32, snapping="midpoint"), dict(mode="ffm", M=32, snapping="integer"),
         dict(mode="ffm", M=64, snapping="midpoint"), dict(mode="ffm_adaptive", M=64, snapping="midpoint")]
expected = [ffmip.filter(mip, quads, **c).colors for c in cases]
stop, clears, differ = threading.Event(), [0], []
def clear():
    while not stop.is_set():
        ffmip.clear_table_memory()
        clears[0] += 1
def run(reps):
    for _ in range(reps):
        for c, want in zip(cases, expected):
            if not np.array_equal(ffmip.filter(mip, quads, **c).colors, want):
                differ.append(c)
filters = [threading.Thread(target=run, args=(2,)) for _ in range(2)]
clearer = threading.Thread(target=clear)
clearer.start()
for t in filters: t.start()
for t in filters: t.join()
stop.set()
clearer.join()
print(json.dumps({"clears": clears[0], "differ": differ, "built": ffmip.table_cache_stats()["built"]}))
"""


def test_clearing_table_memory_while_filters_run_frees_nothing_in_use():
    """Two threads filter ffm (M = 32 with both snappings, M = 64) and
    ffm_adaptive while a third clears the table memory as fast as it can; every result
    equals the undisturbed one."""
    out = _last_json(_python(CLEAR_WHILE_FILTERING, timeout=300))
    assert out["differ"] == []
    # the clears really landed between batches: tables were built again
    assert out["clears"] > 100 and out["built"] > 2 * 4, out


# ---- A cache folder others can write -------------------------------------------------


def _reference_colors(mip):
    """QUAD's colours, the table built and written; the memory cleared after."""
    ffmip.clear_table_memory()
    r, _ = _run(mip)
    ffmip.clear_table_memory()
    return r.colors


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name != TABLE)


def test_a_fifo_at_the_table_path_neither_blocks_nor_stays(tmp_path):
    """Opening a FIFO for reading blocks until a writer comes: the loader must
    not, and the FIFO is replaced by the table."""
    cache = tmp_path / "cache"
    cache.mkdir()
    os.mkfifo(cache / TABLE)
    code = f"""
import json, numpy as np, ffmip
mip = ffmip.MipMap(np.random.default_rng(0).random((32, 32, 3)).astype(np.float32))
ffmip.filter(mip, np.array({QUAD.tolist()!r}), mode="ffm", M=8)
print(json.dumps(ffmip.table_cache_stats()))
"""
    stats = _last_json(_python(code, timeout=60, FFMIP_CACHE_DIR=str(cache)))
    assert stats == {"built": 1, "loaded": 0, "rejected": 1, "written": 1}
    assert (cache / TABLE).is_file() and _temporaries(cache) == []


def test_a_link_planted_at_the_old_temporary_name_is_never_followed(cache_dir, mip, tmp_path_factory):
    """The writer once wrote `<table>.tmp` through whatever stood there: a
    link there made it overwrite the link's target outside the cache."""
    victim = tmp_path_factory.mktemp("outside") / "victim.txt"
    victim.write_bytes(b"not the cache's")
    (cache_dir / (TABLE + ".tmp")).symlink_to(victim)
    _, d = _run(mip)
    assert d == {"built": 1, "loaded": 0, "rejected": 0, "written": 1}
    assert victim.read_bytes() == b"not the cache's"
    assert (cache_dir / TABLE).is_file() and not (cache_dir / TABLE).is_symlink()
    assert _temporaries(cache_dir) == [TABLE + ".tmp"]  # the planted link, left alone; no temporary of ours


def test_a_link_at_the_table_path_is_refused_and_replaced(cache_dir, mip, tmp_path_factory):
    """Even a link to a good table is not read through; renaming the new table
    into place replaces the link, never its target."""
    colors = _reference_colors(mip)
    outside = tmp_path_factory.mktemp("outside") / "outside.table"
    outside.write_bytes((cache_dir / TABLE).read_bytes())
    good = outside.read_bytes()
    (cache_dir / TABLE).unlink()
    (cache_dir / TABLE).symlink_to(outside)
    r, d = _run(mip)
    assert d == {"built": 1, "loaded": 0, "rejected": 1, "written": 1}
    assert np.array_equal(r.colors, colors)
    assert outside.read_bytes() == good
    assert not (cache_dir / TABLE).is_symlink() and (cache_dir / TABLE).read_bytes() == good


def test_a_directory_at_the_table_path_is_reported_once_then_left_alone(cache_dir, mip, capfd):
    colors = _reference_colors(mip)
    (cache_dir / TABLE).unlink()
    (cache_dir / TABLE).mkdir()
    capfd.readouterr()
    r, d = _run(mip)
    assert d == {"built": 1, "loaded": 0, "rejected": 1, "written": 0}
    assert np.array_equal(r.colors, colors)
    message = capfd.readouterr().err
    assert message.count("ffmip: table cache: cannot write") == 1 and TABLE in message, message
    # the rest of the session: built in memory, neither read nor written nor said again
    for _ in range(3):
        ffmip.clear_table_memory()
        r, d = _run(mip)
        assert d == {"built": 1, "loaded": 0, "rejected": 0, "written": 0}
        assert np.array_equal(r.colors, colors)
    assert capfd.readouterr().err == ""
    assert (cache_dir / TABLE).is_dir() and _temporaries(cache_dir) == []
    # choosing the folder again retries the path: once the directory is gone, the table is written
    (cache_dir / TABLE).rmdir()
    ffmip.set_cache_directory(cache_dir)
    ffmip.clear_table_memory()
    _, d = _run(mip)
    assert d == {"built": 1, "loaded": 0, "rejected": 0, "written": 1}
    assert (cache_dir / TABLE).is_file()


def test_an_unwritable_folder_only_costs_rebuilds(cache_dir, mip, tmp_path_factory, capfd):
    """A folder that cannot be created (its parent is a file: no mode stops
    root, this does) holds no table: each is built, none is rejected or said."""
    colors = _reference_colors(mip)
    assert _temporaries(cache_dir) == []  # writing the table left nothing beside it
    blocker = tmp_path_factory.mktemp("blocked") / "a-file"
    blocker.write_bytes(b"")
    ffmip.set_cache_directory(blocker / "cache")  # cache_dir's teardown restores the session's folder
    for _ in range(2):
        ffmip.clear_table_memory()
        r, d = _run(mip)
        assert d == {"built": 1, "loaded": 0, "rejected": 0, "written": 0}
        assert np.array_equal(r.colors, colors)
    assert "ffmip" not in capfd.readouterr().err


# ---- Where the folder is ---------------------------------------------------------------


def test_a_relative_cache_folder_is_resolved_when_first_used(tmp_path):
    """FFMIP_CACHE_DIR=rel is taken against the directory current when the
    first table is needed (not at import), and stays there after a chdir."""
    for d in ("at-import", "at-first-table", "later"):
        (tmp_path / d).mkdir()
    code = """
import json, os, numpy as np, ffmip
mip = ffmip.MipMap(np.zeros((16, 16, 1), np.float32))
quad = np.array([[[0.1, 0.1], [0.6, 0.15], [0.62, 0.3], [0.1, 0.28]]])
os.chdir("../at-first-table")
ffmip.filter(mip, quad, "ffm", M=8)
os.chdir("../later")
ffmip.clear_table_memory()
ffmip.filter(mip, quad, "ffm", M=16)
print(json.dumps(ffmip.table_cache_stats()))
"""
    stats = _last_json(_python(code, timeout=120, cwd=tmp_path / "at-import", FFMIP_CACHE_DIR="rel"))
    assert stats["written"] == 2
    assert [p.name for p in tmp_path.rglob("*.table")] and all(
        p.parent == tmp_path / "at-first-table" / "rel" for p in tmp_path.rglob("*.table"))
    assert list((tmp_path / "at-import").iterdir()) == [] and list((tmp_path / "later").iterdir()) == []


def test_set_cache_directory_makes_a_relative_folder_absolute_at_once(tmp_path, monkeypatch, mip,
                                                                       _isolated_table_cache):
    monkeypatch.chdir(tmp_path)
    ffmip.set_cache_directory("rel")
    try:
        monkeypatch.chdir(tmp_path / "..")
        ffmip.clear_table_memory()
        _, d = _run(mip)
    finally:
        ffmip.set_cache_directory(_isolated_table_cache)
    assert d["written"] == 1 and (tmp_path / "rel" / TABLE).is_file()
