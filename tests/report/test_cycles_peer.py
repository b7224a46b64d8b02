"""ffmip.report.peers.cycles: Cycles renders of a 48 x 48 checkerboard view,
their pixels in the Scene's order, their convergence toward ffmip's
reference, and the samples-to-match interpolation."""

import math
import sys

import numpy as np
import pytest

import ffmip
from conftest import require
from ffmip import synthetic
from ffmip.metrics import rmse
from ffmip.report.context import REFERENCE, ModeSpec, ReportContext, Scene
from ffmip.report.peers import PeerUnavailable, cycles

SIZE = 48


def _scene(builder="checkerboard", frame=1, **args) -> Scene:
    """A builder's view at ``frame`` as the report's Scene (48 x 48, texture
    256 unless ``args`` say otherwise): masked pixels in row-major order, row
    0 at the bottom."""
    bpy = require("bpy")
    from ffmip.blender import images, scene_footprints, scenes

    args = dict(size=SIZE, texture=256) | args
    bs = scenes.BUILDERS[builder](**args)
    bs.frame_set(frame)
    name = scenes.IMAGES[builder]
    fp = scene_footprints.footprints(bs, image=name)
    image = bpy.data.images[name]
    mip = ffmip.MipMap(images.image_texels(image)[..., :3], images.image_wrap(image))
    return Scene(builder, builder, fp.shape, fp.quads[fp.mask], np.flatnonzero(fp.mask), mip, builder, args, name,
                 frame, f"{builder}@{frame}")


@pytest.fixture(scope="module")
def scene():
    return _scene()


@pytest.fixture(scope="module")
def ctx(scene, tmp_path_factory):
    # the reference among the modes: an RMSE of 0, below any floor
    modes = [ModeSpec.of("trilinear"), ModeSpec.of("ffm", M=16), REFERENCE]
    return ReportContext(tmp_path_factory.mktemp("report"), quick=True, scenes=[scene], modes=modes, peers=[cycles])


def test_quick_results_one_per_spp_and_cache(ctx, scene):
    got = ctx.peer_results(scene)
    caches = cycles.cache_series()
    assert [r.spec for r in got] == [cycles.spec(s, c) for c in caches for s in cycles.QUICK_SAMPLES]
    for r in got:
        assert r.spec.family == cycles.FAMILY and r.spec.options is None
        assert r.colors.shape == (scene.pixel_count, 3) and r.colors.dtype == np.float32
        assert r.level is None and r.texels is None and r.path is None
        assert r.seconds_per_frame > 0
        assert r.ns_per_pixel_all == pytest.approx(r.seconds_per_frame / scene.pixel_count * 1e9)
        assert r.ns_per_pixel_1 > 0
        assert "whole renders" in r.notes and "Closest" in r.notes
        assert "differed" not in r.notes  # Cycles' samples do not depend on the thread count
    if caches == (False,):
        assert all("no texture cache in this bpy" in r.notes for r in got)


def test_pixels_follow_the_scene_order(ctx, scene):
    """4 spp is near the reference in the Scene's order (row 0 at the bottom);
    the same render with its rows flipped (the EXR's top-first order) is not."""
    ref = ctx.reference(scene).colors
    r = ctx.result(scene, cycles.spec(4, False))
    flipped = ctx.image(scene, r.colors)[::-1].reshape(-1, 3)[scene.pixels]
    assert rmse(r.colors, ref) < 0.2  # 0.140 measured
    assert rmse(flipped, ref) > 2.5 * rmse(r.colors, ref)
    assert rmse(r.colors, ref) < rmse(ctx.result(scene, cycles.spec(1, False)).colors, ref)


def test_exr_rows_as_blender_reads_them(tmp_path):
    bpy = require("bpy")
    texels = np.random.default_rng(1).random((5, 7, 4)).astype(np.float32)
    path = tmp_path / "t.exr"
    cycles.write_exr(path, texels)
    np.testing.assert_array_equal(cycles.read_exr(path), texels)
    img = bpy.data.images.load(str(path), check_existing=False)
    px = np.empty(5 * 7 * 4, np.float32)
    img.pixels.foreach_get(px)  # Blender's image buffer: row 0 at the bottom
    bpy.data.images.remove(img)
    np.testing.assert_allclose(px.reshape(5, 7, 4), texels, atol=1e-6)


def test_error_falls_toward_a_small_floor(scene):
    """RMSE against the reference falls at least as fast as 1/sqrt(spp) at
    first (Cycles' stratified samples do better), then levels off; at 256
    spp the render is nearer the screen-space mean of the reference
    (screen_reference) than the reference itself, and still converging to it: the floor is the
    perspective weighting inside a pixel, and it is small."""
    ref = ffmip.filter(scene.mip, scene.quads, "reference").colors
    renders = cycles.render_sweep(scene, (1, 4, 16, 64, 256), caches=(False,))
    errors = [rmse(r.colors, ref) for r in renders]
    assert all(a / b > 1.8 for a, b in zip(errors[:3], errors[1:4])), errors  # 4x spp: 2.0, 2.6, 2.2 measured
    screen = cycles.screen_reference(scene)
    floor = rmse(screen, ref)
    assert 0.005 < floor < 0.02  # 0.0125 measured
    assert errors[-1] < 1.5 * floor  # 0.0156 at 256 spp
    to_screen = [rmse(r.colors, screen) for r in renders]
    assert to_screen[-1] < 0.7 * errors[-1]  # 0.0086 against 0.0156 measured
    # from 64 to 256 spp the distance to the screen-space mean still falls (2.3x),
    # the distance to the reference has slowed down (1.5x)
    assert to_screen[-2] / to_screen[-1] > 1.8 > errors[-2] / errors[-1]


def test_renders_the_scene_frame():
    """An animated camera: the render at frame 12 matches frame 12's
    footprints, not frame 1's."""
    s12, s1 = _scene("camera_animation", 12, frames=12), _scene("camera_animation", 1, frames=12)
    (r,) = cycles.render_sweep(s12, (4,), caches=(False,))
    ref12 = ffmip.filter(s12.mip, s12.quads, "reference").colors
    assert rmse(r.colors, ref12) < 0.2  # 0.158 measured
    both = np.intersect1d(s12.pixels, s1.pixels)
    ref1 = ffmip.filter(s1.mip, s1.quads[np.searchsorted(s1.pixels, both)], "reference").colors
    at12 = r.colors[np.searchsorted(s12.pixels, both)]
    assert rmse(at12, ref1) > 2 * rmse(at12, ref12[np.searchsorted(s12.pixels, both)])  # 0.586 measured


def test_renders_print_nothing(scene, capfd):
    """Blender's per-render progress (stdout, from C) stays out of the
    report's output."""
    capfd.readouterr()
    cycles.render_sweep(scene, (1,), caches=(False,))
    assert capfd.readouterr().out == ""


def test_texture_cache_where_bpy_has_one(scene):
    bpy = require("bpy")
    has = "use_texture_cache" in bpy.types.RenderSettings.bl_rna.properties
    assert cycles.has_texture_cache() == has == (bpy.app.version >= (5, 0, 0))
    if not has:
        with pytest.raises(ValueError, match="no texture cache"):
            cycles.render_sweep(scene, (1,), caches=(True,))
        return
    before = bpy.context.preferences.filepaths.texture_cache_directory
    on, off = cycles.render_sweep(scene, (4,), caches=(True, False))
    assert bpy.context.preferences.filepaths.texture_cache_directory == before
    assert (on.cache, off.cache) == (True, False)
    assert on.tx_files == 1 and off.tx_files == 0  # the cache made its .tx of the texture in the temporary folder
    ref = ffmip.filter(scene.mip, scene.quads, "reference").colors
    assert rmse(on.colors, ref) < 0.2


def test_section_tables(ctx, scene):
    sec = cycles.section(ctx)
    data = sec.data["scenes"][scene.key]
    assert 0 < data["floor_rmse"] < 0.05
    series = cycles.cache_series()
    assert len(data["sweep"]) == len(series)
    assert len(data["matches"]) == len(ctx.modes) * len(series)
    for m in data["matches"]:
        if m["mode"] == REFERENCE.label:
            assert m["reached"] == "below the floor" and m["samples"] is None
            continue
        assert m["reached"] in ("interpolated", "at 1 spp", "not reached")
        if m["reached"] == "interpolated":
            assert 1 < m["samples"] < max(cycles.QUICK_SAMPLES)
    assert data["supersample"] == cycles.supersample(scene) == 4
    assert data["slope"]["cache off"] < -0.4  # 1 to 4 spp: -0.51 measured
    assert "| trilinear |" in sec.markdown and "| floor |" in sec.markdown and "never (floor)" in sec.markdown


def test_synthetic_sets_have_nothing_to_render(tmp_path):
    quads = synthetic.standard_sets(64, 10)["isotropic"]
    s = Scene("synthetic:isotropic", "iso", (1, 10), quads, np.arange(10), ffmip.MipMap(synthetic.checkerboard(64, 4)),
              None, {}, None, 1)
    ctx = ReportContext(tmp_path, quick=True, scenes=[s], modes=[ModeSpec.of("trilinear")], peers=[cycles])
    assert cycles.results(ctx, s) == []
    assert "Cycles did not run: no scene has a builder" in cycles.section(ctx).markdown
    with pytest.raises(ValueError, match="no builder"):
        cycles.render_sweep(s)


def test_scenes_outside_the_list_are_not_rendered(tmp_path):
    """Only cycles.SCENES are rendered (minutes each at full size); another
    builder's scene gets no results and costs no render."""
    quads = synthetic.standard_sets(64, 10)["isotropic"]
    s = Scene("tunnel", "tunnel", (1, 10), quads, np.arange(10), ffmip.MipMap(synthetic.checkerboard(64, 4)),
              "tunnel", {"size": 10}, "checkerboard", 1)
    assert "tunnel" not in cycles.SCENES and "checkerboard" in cycles.SCENES
    ctx = ReportContext(tmp_path, quick=True, scenes=[s], modes=[ModeSpec.of("trilinear")], peers=[cycles])
    assert cycles.results(ctx, s) == []


def test_section_without_peers_says_so(scene, tmp_path):
    ctx = ReportContext(tmp_path, quick=True, scenes=[scene], modes=[ModeSpec.of("trilinear")], peers=[])
    sec = cycles.section(ctx)
    assert "Cycles did not run: this run was asked for no peers" in sec.markdown and sec.data["scenes"] == {}


def test_without_bpy_the_peer_is_unavailable(ctx, scene, monkeypatch):
    monkeypatch.setitem(sys.modules, "bpy", None)
    with pytest.raises(PeerUnavailable, match="pip install bpy"):
        cycles.results(ctx, scene)


def test_convergence_slope_over_the_noisy_renders():
    pts = [cycles.SweepPoint(s, 0.3 / math.sqrt(s) + 0.01, 0.01 * s) for s in (1, 4, 16, 64, 256)]
    # above twice a floor of 0.015: 1..64 spp (RMSE 0.31 .. 0.0475), not 256 (0.0288)
    slope = cycles.convergence_slope(pts, 0.015)
    exact = cycles.convergence_slope(pts[:4], 0.0)
    assert slope == pytest.approx(exact) and -0.5 < slope < -0.4
    assert cycles.convergence_slope([cycles.SweepPoint(s, 0.3 / math.sqrt(s), 1.0) for s in (1, 4)], 0.0) == \
        pytest.approx(-0.5)
    assert cycles.convergence_slope(pts, 0.2) is None  # one render above 0.4


def test_spp_to_match_interpolates_log_log():
    pts = [cycles.SweepPoint(s, 0.3 / math.sqrt(s), 0.01 * s) for s in (1, 4, 16, 64)]
    m = cycles.spp_to_match(pts, 0.3 / math.sqrt(8))
    assert m.reached == "interpolated"
    assert m.samples == pytest.approx(8) and m.seconds == pytest.approx(0.08)
    assert cycles.spp_to_match(pts[::-1], 0.3 / math.sqrt(32)).samples == pytest.approx(32)  # any order
    assert cycles.spp_to_match(pts, 0.5) == cycles.Match(1, 0.01, "at 1 spp")
    assert cycles.spp_to_match(pts, 0.01) == cycles.Match(None, None, "not reached")
    # the first crossing counts when noise makes the errors rise again
    bumpy = [cycles.SweepPoint(1, 0.4, 1.0), cycles.SweepPoint(4, 0.1, 4.0), cycles.SweepPoint(16, 0.2, 16.0)]
    assert cycles.spp_to_match(bumpy, 0.2).samples == pytest.approx(4 ** 0.5)
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError):
            cycles.spp_to_match(pts, bad)
    with pytest.raises(ValueError):
        cycles.spp_to_match([], 0.1)
