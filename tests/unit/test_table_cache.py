"""The table cache: built lazily, written to disk, loaded by a later process
state, and a damaged file is rejected and rebuilt, never trusted."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import ffmip

# One footprint that FFM M=8 midpoint filters through the 2 x 4 table only.
QUAD = np.array([[[0.30, 0.30], [0.34, 0.30], [0.34, 0.42], [0.30, 0.42]]])
TABLE = f"ffmip-{ffmip.__version__}-r2-M8-midpoint-2x4.table"  # r: the generator revision in tables.cpp


@pytest.fixture
def cache_dir(tmp_path, _isolated_table_cache):
    ffmip.set_cache_directory(tmp_path)
    ffmip.clear_table_memory()
    yield tmp_path
    ffmip.clear_table_memory()
    ffmip.set_cache_directory(_isolated_table_cache)


@pytest.fixture(scope="module")
def mip():
    return ffmip.MipMap(np.random.default_rng(0).random((32, 32, 3)).astype(np.float32))


def _run(mip, weights="byte"):
    before = ffmip.table_cache_stats()
    r = ffmip.filter(mip, QUAD, mode="ffm", M=8, weights=weights)
    after = ffmip.table_cache_stats()
    assert int(r.path[0]) == int(ffmip.FilterPath.FFM)
    return r, {k: after[k] - before[k] for k in after}


def test_first_filter_builds_and_writes_second_loads(cache_dir, mip):
    r1, d1 = _run(mip)
    assert d1 == {"built": 1, "loaded": 0, "rejected": 0, "written": 1}
    assert [p.name for p in cache_dir.iterdir()] == [TABLE]
    # in memory now: no disk traffic
    r2, d2 = _run(mip)
    assert d2 == {"built": 0, "loaded": 0, "rejected": 0, "written": 0}
    # a fresh process state: loaded from disk, not built
    ffmip.clear_table_memory()
    r3, d3 = _run(mip)
    assert d3 == {"built": 0, "loaded": 1, "rejected": 0, "written": 0}
    for r in (r2, r3):
        assert np.array_equal(r.colors, r1.colors)
    # and the float weights of the loaded table equal a fresh build
    from ffmip import _native, tables

    s = tables.SNAPPINGS["midpoint"]
    assert np.array_equal(_native.table_weights(8, s, 2, 4, False, True), _native.table_weights(8, s, 2, 4, False, False))


def _damage_and_check(cache_dir, mip, damage):
    r1, _ = _run(mip)
    path = cache_dir / TABLE
    damage(path)
    ffmip.clear_table_memory()
    r2, d = _run(mip)
    assert d == {"built": 1, "loaded": 0, "rejected": 1, "written": 1}, d
    assert np.array_equal(r1.colors, r2.colors)
    # the rewritten file is good again
    ffmip.clear_table_memory()
    r3, d = _run(mip)
    assert d == {"built": 0, "loaded": 1, "rejected": 0, "written": 0}, d
    assert np.array_equal(r1.colors, r3.colors)


def _flip(offset_from_end):
    def damage(path):
        data = bytearray(path.read_bytes())
        data[len(data) - offset_from_end] ^= 0x5A
        path.write_bytes(bytes(data))
    return damage


@pytest.mark.parametrize("damage", [
    pytest.param(_flip(3), id="payload-byte-flipped"),
    pytest.param(_flip(4 * 200), id="payload-weight-flipped"),
    pytest.param(lambda p: p.write_bytes(p.read_bytes()[:-4]), id="truncated-one-weight"),
    pytest.param(lambda p: p.write_bytes(p.read_bytes()[:20]), id="truncated-header"),
    pytest.param(lambda p: p.write_bytes(b""), id="empty"),
    pytest.param(lambda p: p.write_bytes(p.read_bytes() + b"\0"), id="trailing-byte"),
    pytest.param(lambda p: p.write_bytes(b"X" + p.read_bytes()[1:]), id="bad-magic"),
    pytest.param(lambda p: p.write_bytes(os.urandom(len(p.read_bytes()))), id="random-bytes"),
])
def test_damaged_cache_file_is_rejected_and_rebuilt(cache_dir, mip, damage):
    _damage_and_check(cache_dir, mip, damage)


def test_weights_out_of_range_with_a_matching_checksum_are_rejected(cache_dir, mip):
    """A file whose checksum was recomputed over bad weights (a buggy or hostile
    writer) still fails: weights must lie in [0, 1]. The payload hash is FNV-1a
    64 over the float32 weights, the last 8 bytes of the 56-byte header."""
    r1, _ = _run(mip)
    path = cache_dir / TABLE
    data = bytearray(path.read_bytes())

    def rewrite(index, value):
        header, payload = data[:56], np.frombuffer(bytes(data[56:]), np.float32).copy()
        payload[index] = value
        h = 1469598103934665603
        for b in payload.tobytes():
            h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
        header[48:56] = h.to_bytes(8, "little")
        path.write_bytes(bytes(header) + payload.tobytes())

    # control: the same weights re-hashed here load (so this hash is the
    # core's, and the rejection below is the range check, not the checksum)
    rewrite(5, np.frombuffer(bytes(data[56:]), np.float32)[5])
    ffmip.clear_table_memory()
    _, d = _run(mip)
    assert d == {"built": 0, "loaded": 1, "rejected": 0, "written": 0}, d
    rewrite(5, 7.0)
    ffmip.clear_table_memory()
    r2, d = _run(mip)
    assert d == {"built": 1, "loaded": 0, "rejected": 1, "written": 1}, d
    assert np.array_equal(r1.colors, r2.colors)


def test_a_file_for_another_version_is_not_used(cache_dir, mip):
    _run(mip)
    ffmip.clear_table_memory()
    from ffmip import _native

    _native.set_cache_directory(str(cache_dir), "0.0.0-other")
    try:
        _, d = _run(mip)
        assert d["loaded"] == 0 and d["built"] == 1
    finally:
        ffmip.set_cache_directory(cache_dir)
    assert sorted(p.name for p in cache_dir.iterdir()) == sorted([TABLE, TABLE.replace(ffmip.__version__, "0.0.0-other")])


def test_no_cache_directory_keeps_tables_in_memory_only(cache_dir, mip):
    ffmip.set_cache_directory(None)
    _, d = _run(mip)
    assert d["built"] == 1 and d["written"] == 0
    assert list(cache_dir.iterdir()) == []


def test_only_the_tables_a_batch_needs_are_built(cache_dir, mip):
    _, d = _run(mip)
    assert d["built"] == 1  # M = 8 has two shapes; one was needed
    ffmip.filter(mip, QUAD, mode="trilinear")
    ffmip.filter(mip, QUAD, mode="reference")
    assert len(list(cache_dir.iterdir())) == 1


def test_a_new_process_loads_what_an_earlier_one_wrote(tmp_path):
    code = (
        "import json, numpy as np, ffmip\n"
        "mip = ffmip.MipMap(np.random.default_rng(0).random((32, 32, 3)).astype(np.float32))\n"
        f"q = np.array({QUAD.tolist()!r})\n"
        "r = ffmip.filter(mip, q, mode='ffm', M=8)\n"
        "print(json.dumps({'stats': ffmip.table_cache_stats(), 'colors': r.colors.tolist()}))\n"
    )
    env = dict(os.environ, FFMIP_CACHE_DIR=str(tmp_path))
    out = [json.loads(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                     check=True, timeout=120).stdout) for _ in range(2)]
    assert out[0]["stats"] == {"built": 1, "loaded": 0, "rejected": 0, "written": 1}
    assert out[1]["stats"] == {"built": 0, "loaded": 1, "rejected": 0, "written": 0}
    assert out[0]["colors"] == out[1]["colors"]
    # a damaged file in between: the third process rebuilds
    (tmp_path / TABLE).write_bytes((tmp_path / TABLE).read_bytes()[:-1])
    third = json.loads(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                      check=True, timeout=120).stdout)
    assert third["stats"] == {"built": 1, "loaded": 0, "rejected": 1, "written": 1}
    assert third["colors"] == out[0]["colors"]
