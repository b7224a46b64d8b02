"""The weighting tables: Table 1 by formula, the paper's figures, the shipped
files under tables/, and the weights themselves against polygon clipping."""

from __future__ import annotations

import json
from math import comb
from pathlib import Path

import numpy as np
import pytest

import ffmip
from ffmip import tables as T

import reference_impl as R

REPO = Path(__file__).resolve().parents[2]

# NOTES.md's Table 1, transcribed: (M, kind, grid) -> (W in paper, pointers in paper)
PAPER = {
    (8, "MS", (2, 4)): (2_688, 400),
    (8, "I", (3, 5)): (13_728, 2_955),
    (16, "MS", (4, 4)): (29_568, 3_136),
    (16, "MS", (2, 8)): (53_760, 3_136),
    (16, "I", (5, 5)): (48_576, 14_425),
    (16, "I", (3, 9)): (139_840, 18_279),
    (32, "MS", (2, 16)): (952_320, 30_784),
    (32, "MS", (4, 8)): (364_800, 30_784),
    (32, "I", (3, 17)): (1_975_680, 127_551),
    (32, "I", (5, 9)): (865_536, 87_165),
    (64, "MS", (8, 8)): (2_999_808, 254_080),
    (64, "I", (9, 9)): (5_015_552, 518_481),
}
# The figures NOTES.md's table shows differing from the formula (its text
# says "four"; the table lists these five, MS 2x8 sharing MS 4x4's pointers).
PAPER_SLIPS = {
    (16, "MS", (4, 4), "pointers"),
    (16, "MS", (2, 8), "pointers"),
    (16, "I", (5, 5), "weights"),
    (16, "I", (3, 9), "weights"),
    (32, "I", (5, 9), "weights"),
}


def _kind(snapping):
    return "MS" if snapping == "midpoint" else "I"


def _paper_key(row):
    gw, gh = row["grid"]
    return (row["M"], _kind(row["snapping"]), (min(gw, gh), max(gw, gh)))


@pytest.fixture(scope="module")
def rows():
    return ffmip.table_sizes()


def test_table_sizes_cover_every_shape(rows):
    got = {(r["M"], r["snapping"], tuple(r["shape"])) for r in rows}
    want = {(M, s, (a, M // a)) for M in (8, 16, 32, 64) for s in ("midpoint", "integer")
            for a in (2, 4, 8, 16, 32) if 2 <= a and 2 <= M // a}
    assert got == want and len(rows) == len(want)


def test_table1_by_formula(rows):
    for r in rows:
        a, b = r["shape"]
        gw, gh = (a, b) if r["snapping"] == "midpoint" else (a + 1, b + 1)
        n = gw * gh
        B = 2 * (gw + gh) - 4
        M = r["M"]
        assert a * b == M
        assert tuple(r["grid"]) == (gw, gh)
        assert r["positions"] == n and r["border"] == B
        # counted from the structure really built
        assert r["weights"] == B * (B - 1) * (n - 2) * M, r
        assert r["pointers"] == n + n * (n - 1) + n * (n - 1) * (n - 2), r
        assert r["complete_weights"] == comb(n, 3) * M, r
        assert r["formula_weights"] == r["weights"] and r["formula_pointers"] == r["pointers"]


def test_paper_figures_agree_except_the_named_slips(rows):
    seen = set()
    for r in rows:
        key = _paper_key(r)
        if key not in PAPER:
            assert r["paper_weights"] is None and r["paper_pointers"] is None, r
            continue
        seen.add(key)
        pw, pp = PAPER[key]
        assert (r["paper_weights"], r["paper_pointers"]) == (pw, pp), r
        for col, paper, built in (("weights", pw, r["weights"]), ("pointers", pp, r["pointers"])):
            if key + (col,) in PAPER_SLIPS:
                assert paper != built, (key, col)
            else:
                assert paper == built, (key, col)
    assert seen == set(PAPER)


def test_complete_table_is_smaller_than_the_papers_for_ms_4x4(rows):
    r = next(r for r in rows if r["M"] == 16 and r["snapping"] == "midpoint" and tuple(r["shape"]) == (4, 4))
    assert r["complete_weights"] == 8_960 < r["weights"] == 29_568


def test_configurations_json_matches_the_core():
    data = json.loads((REPO / "tables" / "configurations.json").read_text())
    listed = [(t["M"], t["snapping"], *t["shape"]) for t in data["tables"]]
    assert listed == T.configurations()
    assert sorted(set(data["M"])) == [8, 16, 32, 64]
    assert set(data["snapping"]) == {"midpoint", "integer"}


def test_committed_table_report_and_checksums_are_not_stale():
    assert T.write(REPO / "tables", check=True) == []


def test_checksums_file_names_every_configuration():
    data = json.loads((REPO / "tables" / "checksums.json").read_text())
    assert set(data) == {f"M{M}-{s}-{a}x{b}" for M, s, a, b in T.configurations()}


# ---- The weights ------------------------------------------------------------------


def _triples(n, count, seed):
    rng = np.random.default_rng(seed)
    out = set()
    while len(out) < min(count, comb(n, 3)):
        out.add(tuple(sorted(rng.choice(n, 3, replace=False).tolist())))
    return sorted(out)


@pytest.mark.parametrize("M,snapping,a,b", [
    (8, "midpoint", 2, 4), (8, "integer", 4, 2), (16, "midpoint", 4, 4), (16, "integer", 2, 8),
    (32, "midpoint", 8, 4), (32, "integer", 4, 8), (64, "midpoint", 8, 8), (64, "integer", 16, 4),
])
def test_table_weights_match_polygon_clipping(M, snapping, a, b):
    w = T.table_weights(M, snapping, a, b, "float")
    gw, gh = R.grid_size(snapping, a, b)
    n = gw * gh
    assert w.dtype == np.float32 and w.shape == (comb(n, 3), M)
    for i, j, k in _triples(n, 150, seed=M + a):
        np.testing.assert_allclose(w[R.triple_index(i, j, k)], R.triangle_weights(snapping, a, b, i, j, k),
                                   rtol=0, atol=1e-6)


@pytest.mark.parametrize("M,snapping,a,b", [(8, "midpoint", 2, 4), (16, "integer", 4, 4), (32, "midpoint", 4, 8),
                                            (64, "integer", 8, 8)])
def test_table_rows_sum_to_the_triangle_area(M, snapping, a, b):
    w = T.table_weights(M, snapping, a, b, "float").astype(np.float64)
    gw, gh = R.grid_size(snapping, a, b)
    n = gw * gh
    P = np.array([R.position(snapping, a, b, p) for p in range(n)])
    k = np.arange(2, n)
    tri = np.array([(i, j, kk) for kk in range(2, n) for j in range(1, kk) for i in range(j)])
    assert np.array_equal([R.triple_index(*t) for t in tri[:: max(1, len(tri) // 500)]],
                          np.arange(len(tri))[:: max(1, len(tri) // 500)])
    p0, p1, p2 = P[tri[:, 0]], P[tri[:, 1]], P[tri[:, 2]]
    area = 0.5 * np.abs((p1[:, 0] - p0[:, 0]) * (p2[:, 1] - p0[:, 1]) - (p2[:, 0] - p0[:, 0]) * (p1[:, 1] - p0[:, 1]))
    np.testing.assert_allclose(w.sum(1), area, atol=1e-5)
    assert (w >= 0).all() and (w <= 1).all()
    del k


@pytest.mark.parametrize("M,snapping,a,b", [(16, "midpoint", 2, 8), (16, "midpoint", 4, 4), (32, "integer", 2, 16),
                                            (64, "integer", 8, 8), (64, "integer", 4, 16), (64, "midpoint", 32, 2)])
def test_zero_area_triangles_have_exactly_zero_weights(M, snapping, a, b):
    """A collinear position triple covers nothing; any non-zero weight turns a
    collapsed footprint into an arbitrary weighted mean under weights="float"."""
    w = T.table_weights(M, snapping, a, b, "float")
    gw, gh = R.grid_size(snapping, a, b)
    n = gw * gh
    bad = []
    for kk in range(2, n):
        for j in range(1, kk):
            for i in range(j):
                P = [R.position(snapping, a, b, p) for p in (i, j, kk)]
                if R.cross((P[1][0] - P[0][0], P[1][1] - P[0][1]), (P[2][0] - P[0][0], P[2][1] - P[0][1])) == 0:
                    row = w[R.triple_index(i, j, kk)]
                    if (row != 0).any():
                        bad.append(((i, j, kk), float(row.max())))
    assert not bad, f"{len(bad)} collinear triples with non-zero weights, e.g. {bad[0]}"


@pytest.mark.parametrize("M,snapping,a,b", [(8, "integer", 2, 4), (16, "midpoint", 4, 4), (32, "integer", 8, 4),
                                            (64, "midpoint", 2, 32)])
def test_byte_weights_are_round_255_w(M, snapping, a, b):
    w = T.table_weights(M, snapping, a, b, "float")
    wb = T.table_weights(M, snapping, a, b, "byte")
    assert wb.dtype == np.uint8 and wb.shape == w.shape
    # exactly round(255 w) of the stored float weights
    assert np.array_equal(wb.astype(np.int64), R.byte_weight(w))
    # and within half a step of the exact (clipped) coverage
    gw, gh = R.grid_size(snapping, a, b)
    for i, j, k in _triples(gw * gh, 100, seed=M):
        exact = R.triangle_weights(snapping, a, b, i, j, k)
        assert (np.abs(wb[R.triple_index(i, j, k)] - 255 * exact) <= 0.5 + 1e-4).all()


def test_cached_and_fresh_tables_are_identical():
    from ffmip import _native

    for M, snap, a, b in [(8, "midpoint", 4, 2), (32, "integer", 16, 2)]:
        s = T.SNAPPINGS[snap]
        for byte in (False, True):
            assert np.array_equal(_native.table_weights(M, s, a, b, byte, True),
                                  _native.table_weights(M, s, a, b, byte, False))
