"""The report's figure sections (levels, panels, temporal, distribution) on
a tiny synthetic context: the analytic checkerboard view
(``ffmip.synthetic.plane_view``, 32 x 32 pixels) standing in for the
checkerboard and map scenes, no bpy; their numbers against direct
``ffmip.filter`` runs, their figures on disk. One bpy test builds the
temporal section's diagonal view and camera move on a 64 x 64 scene."""

import json
import math
import re

import numpy as np
import pytest

from conftest import require

require("matplotlib")

import ffmip  # noqa: E402
from ffmip import metrics, synthetic, tables  # noqa: E402
from ffmip.report import distribution, levels, panels, plotting, temporal  # noqa: E402
from ffmip.report.context import REFERENCE, ReportContext, Scene  # noqa: E402

SIZE, TEXTURE = 32, 128


def _view(name, texels, shift=(0.0, 0.0), drop=0, key=""):
    quads, mask = synthetic.plane_view(SIZE, SIZE)
    pixels = np.flatnonzero(mask.ravel()).astype(np.int64)[drop:]
    q = quads[mask][drop:] + np.asarray(shift)
    return Scene(name, f"{name} (analytic)", (SIZE, SIZE), q, pixels, ffmip.MipMap(texels), name,
                 {"size": SIZE, "texture": TEXTURE}, None, 1, key)


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    board = _view("checkerboard", synthetic.checkerboard(TEXTURE, 8))
    photo = _view("map", synthetic.value_noise(TEXTURE, seed=3))
    return ReportContext(tmp_path_factory.mktemp("figures"), quick=True, scenes=[board, photo], modes=[])


def _links_resolve(ctx, section):
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", section.markdown)
    assert links
    for link in links:
        path = ctx.out / link
        assert path.is_file(), link
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert path.stat().st_size < plotting.MAX_BYTES, link
    json.dumps(section.data)  # JSON-able, as page.write needs
    return links


def _board(ctx):
    return plotting.scene_of(ctx, "checkerboard")


def test_pixel_order_is_the_papers_top_row_first():
    # a 3-row, 2-column image; flat index row * 2 + col, row 0 at the bottom
    order, scanline = levels.pixel_order((3, 2), np.arange(6))
    assert np.arange(6)[order].tolist() == [4, 5, 2, 3, 0, 1]
    assert scanline.tolist() == [0, 0, 1, 1, 2, 2]
    means = levels.scanline_means(scanline, np.array([5.0, 3.0, 2.0, 2.0, 1.0, 0.0]), 4)
    assert means[:3].tolist() == [4.0, 2.0, 0.5] and math.isnan(means[3])
    assert levels.switch_scanlines(means, range(1, 6)) == {1: 2, 2: 2, 3: 1, 4: 1, 5: 0}


def test_levels_section(ctx):
    sec = levels.section(ctx)
    assert len(_links_resolve(ctx, sec)) == 3
    board = _board(ctx)
    d = sec.data
    assert d["pixels"] == board.pixel_count
    for spec in plotting.PAPER_MODES:
        level = ffmip.filter(board.mip, board.quads, spec.options).level
        assert d["mean_level"][spec.label] == pytest.approx(float(level.mean()), rel=1e-6)
        # switching to a finer level happens lower in the image (a later scanline) for smaller k
        rows = [r for r in d["switch_scanline"][spec.label].values() if r is not None]
        assert rows == sorted(rows, reverse=True)
    fa = ffmip.filter(board.mip, board.quads, "footprint_assembly").level
    m8 = ffmip.filter(board.mip, board.quads, "ffm", M=8).level
    assert d["above_assembly"]["ffm M=8 midpoint"] == pytest.approx(float((m8 - fa).mean()), rel=1e-6)
    assert "Mean level over the" in sec.markdown


def test_panels_section(ctx):
    sec = panels.section(ctx)
    links = _links_resolve(ctx, sec)
    assert len(links) == 2 * (1 + len(panels.MODES))
    for name in ("checkerboard", "map"):
        scene = plotting.scene_of(ctx, name)
        d = sec.data["scenes"][scene.key]
        ref = ffmip.filter(scene.mip, scene.quads, "reference").colors
        for spec in panels.MODES:
            got = ffmip.filter(scene.mip, scene.quads, spec.options).colors
            assert d["modes"][spec.label]["rmse"] == pytest.approx(metrics.rmse(got, ref), rel=1e-6)
            assert d["modes"][spec.label]["contrast"] > 0
        assert 1 <= len(d["crops"]) <= panels.CROPS
        for c in d["crops"]:
            assert c["size"] == panels.crop_size(scene.size)
            assert 0 <= c["x"] <= SIZE - c["size"] and 0 <= c["y"] <= SIZE - c["size"]
        assert d["difference_scale"] > 0
    assert sec.markdown.count("- M = ") == 4  # two of the paper's statements per scene


def _pairs(ctx):
    """A sideways camera move on the analytic plane is a shift of every
    footprint along u; the animation stand-in also loses ten pixels."""
    tex = synthetic.checkerboard(TEXTURE, 8)
    diag = temporal.Pair(_view("checkerboard", tex, key="t:a"), _view("checkerboard", tex, (0.003, 0), key="t:b"))
    anim = temporal.Pair(_view("checkerboard", tex, key="t:c"), _view("checkerboard", tex, (0.01, 0), 10, key="t:d"))
    return {"diagonal": [diag], "animation": [anim]}


def test_pair_shares_the_pixels_both_views_cover(ctx):
    pair = _pairs(ctx)["animation"][0]
    ib, ia = pair.shared()
    assert len(ib) == pair.before.pixel_count - 10
    assert np.array_equal(pair.before.pixels[ib], pair.after.pixels[ia])


def test_temporal_measures(ctx):
    pairs = _pairs(ctx)
    pair = pairs["diagonal"][0]
    d = temporal.measure(ctx, [pair])
    ref = d["modes"][REFERENCE.label]
    assert ref["flicker"] == 0.0
    ib, ia = pair.shared()

    def change(options):
        a = ffmip.filter(pair.after.mip, pair.after.quads[ia], options).colors[:, :3].astype(np.float64)
        return a - ffmip.filter(pair.before.mip, pair.before.quads[ib], options).colors[:, :3]

    r, t = change("reference"), change("trilinear")
    want = math.sqrt(float(((t - r) ** 2).sum()) / float((r * r).sum()))
    assert d["modes"]["trilinear"]["flicker"] == pytest.approx(want, rel=1e-6)
    for m in d["modes"].values():
        assert sum(m["histogram"]) == m["pixels"] == len(ib)
        assert 0 <= m["tail"] <= 1
    # ffm_adaptive's flicker energy split by the path each pixel took before the move
    adaptive = plotting.ADAPTIVE.options
    paths = ffmip.filter(pair.before.mip, pair.before.quads[ib], adaptive).path
    a = change(adaptive)
    by_path = d["modes"][plotting.ADAPTIVE.label]["by_path"]
    assert by_path["pixels"] == metrics.path_distribution(paths)
    energy = ((a - r) ** 2).sum(axis=1)
    tri = np.isin(paths, [int(ffmip.FilterPath.BILINEAR), int(ffmip.FilterPath.TRILINEAR)])
    assert by_path["flicker_energy"]["trilinear"] == pytest.approx(energy[tri].sum() / energy.sum(), rel=1e-6)
    # no move: nothing changes, and flicker is undefined (the reference does not change either)
    still = temporal.Pair(pair.before, pair.before)
    s = temporal.measure(ctx, [still])
    assert all(math.isnan(m["flicker"]) and m["histogram"][0] == m["pixels"] for m in s["modes"].values())


def test_temporal_section_records_flicker_for_the_targets(ctx):
    sec = temporal.section(ctx, _pairs(ctx))
    assert len(_links_resolve(ctx, sec)) == 4
    assert ctx.facts["flicker"] == {k: v["flicker"] for k, v in sec.data["diagonal"]["modes"].items()}
    assert ctx.facts["flicker_animation"]["trilinear"] == sec.data["animation"]["modes"]["trilinear"]["flicker"]
    assert "Flicker of ffm_adaptive M=16 midpoint" in sec.markdown


def test_sections_without_their_scenes_say_so(tmp_path):
    aniso = Scene("synthetic:aniso_4", "4:1 rectangles", (1, 50), synthetic.standard_sets(TEXTURE, 50)["aniso_4"],
                  np.arange(50, dtype=np.int64), ffmip.MipMap(synthetic.checkerboard(TEXTURE, 8)), None, {}, None, 1)
    bare = ReportContext(tmp_path, quick=True, scenes=[aniso], modes=[])
    for module in (levels, panels, temporal):
        sec = module.section(bare)
        assert "This run has" in sec.markdown and not re.search(r"!\[", sec.markdown)
    assert "table1" in distribution.section(bare).data  # Table 1 needs no scene
    assert "flicker" not in bare.facts


def test_distribution_section(ctx):
    sec = distribution.section(ctx)
    _links_resolve(ctx, sec)
    d = sec.data["distribution"]
    board = _board(ctx)
    paths = ffmip.filter(board.mip, board.quads, "ffm_adaptive").path
    ours = d["ours"]
    assert {k: v for k, v in ours.items() if k != "one_window"} == metrics.path_distribution(paths)
    # the paper's "FFM with M texels" is its FFM less two windows; ours counts every other FFM path alike
    assert ours["one_window"] == pytest.approx(ours["ffm_total"] - ours["two_windows"])
    assert d["paper"]["one_window"] == pytest.approx((28_656 - 8_836) / 275_334)
    assert ours["trilinear"] + ours["ffm_total"] == pytest.approx(1.0)
    assert ours["ffm"] + ours["two_windows"] + sum(ours["other"].values()) == pytest.approx(ours["ffm_total"])
    assert d["paper_pixels"] == metrics.FIG9["pixels"]
    assert d["delta_points"]["trilinear"] == pytest.approx(100 * (ours["trilinear"] - 246_678 / 275_334))
    t = sec.data["table1"]
    assert len(t["rows"]) == len(tables.configurations())
    # NOTES.md: every figure of Table 1 that the built structure does not reproduce is a slip of the paper's
    # own closed forms; the MS 4x4/2x8 pointers and the I 5x5, 3x9, 5x9 weights (both orientations)
    assert t["differing"] == t["differing_built_is_formula"] == 8
    assert f"{t['weights_match']} of {t['paper_rows']} rows" in sec.markdown


def test_bpy_diagonal_view_and_camera_move():
    require("bpy")
    mip = ffmip.MipMap(synthetic.checkerboard(TEXTURE, 16))
    pair = temporal.diagonal_pair(64, TEXTURE, mip)
    assert pair.before.size == pair.after.size == (64, 64)
    assert pair.before.pixel_count > 64 * 64 // 2
    ib, ia = pair.shared()
    assert len(ib) > 0.95 * pair.before.pixel_count
    # a sideways translation moves every ground point under a pixel by the camera's own step
    # (one texture tile a world unit), along the camera's right, 45 degrees from u
    step = temporal.sideways_step(64)
    yaw = math.radians(temporal.YAW_DEG)
    moved = pair.after.quads[ia] - pair.before.quads[ib]
    near = np.abs(moved - step * np.array([math.cos(yaw), math.sin(yaw)])).max(axis=(1, 2))
    assert np.median(near) < 1e-2 * step
    # the view is diagonal: along the image's middle row u and v both change
    mid = pair.before.quads[(pair.before.pixels // 64) == 20].mean(axis=1)
    assert np.ptp(mid[:, 0]) > 0 and np.ptp(mid[:, 1]) > 0
    anim = temporal.animation_pairs(64, TEXTURE, mip, range(1, 3))
    assert [(p.before.frame, p.after.frame) for p in anim] == [(1, 2)]
    assert not np.array_equal(anim[0].before.quads[:100], anim[0].after.quads[:100])
