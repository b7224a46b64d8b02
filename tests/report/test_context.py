"""ffmip.report.context: the cache, the pixel-to-image mapping and the names
every section and peer relies on (no bpy, synthetic footprints)."""

import numpy as np
import pytest

import ffmip
from ffmip import synthetic
from ffmip.report.context import REFERENCE, ModeResult, ModeSpec, ReportContext, Scene, slug
from ffmip.report.peers import PeerUnavailable


def _scene(n=300, key=""):
    mip = ffmip.MipMap(synthetic.checkerboard(128, 8))
    quads = synthetic.standard_sets(128, n)["aniso_4"]
    # a 20 x 20 image whose pixels are a scattered subset, to see image() place them
    pixels = np.random.default_rng(0).choice(400, n, replace=False).astype(np.int64)
    return Scene("synthetic:aniso_4", "4:1 rectangles", (20, 20), quads, pixels, mip, None, {}, None, 1, key)


class _Peer:
    def __init__(self, family, fail=None):
        self.FAMILY = family
        self.calls = 0
        self.fail = fail

    def results(self, ctx, scene):
        self.calls += 1
        if self.fail:
            raise PeerUnavailable(self.fail)
        return [ModeResult(ModeSpec("fake bilinear", None, self.FAMILY), ctx.result(scene, ModeSpec.of("bilinear")).colors)]


def test_labels_are_unique_and_slugs_name_files():
    specs = [ModeSpec.of("ffm", M=m, snapping=s) for m in ffmip.TABLE_M for s in ffmip.SNAPPINGS]
    specs += [ModeSpec.of("trilinear"), ModeSpec.of("ffm_adaptive", preset="best"), REFERENCE]
    assert len({s.label for s in specs}) == len(specs) == len({s.slug for s in specs})
    assert ModeSpec.of("ffm", M=16).label == "ffm M=16 midpoint"
    assert ModeSpec.of("trilinear", threads=1) == ModeSpec.of("trilinear", threads=1)
    assert ModeSpec.of("trilinear", threads=1).label == "trilinear"
    assert slug("ffm M=16 midpoint") == "ffm-m-16-midpoint"
    with pytest.raises(ValueError):
        slug("  ")


def test_result_is_cached_and_matches_filter(tmp_path):
    scene = _scene()
    spec = ModeSpec.of("ffm", M=8)
    ctx = ReportContext(tmp_path, quick=True, scenes=[scene], modes=[spec])
    r = ctx.result(scene, spec)
    assert r is ctx.result(scene, spec)
    direct = ffmip.filter(scene.mip, scene.quads, "ffm", M=8)
    np.testing.assert_array_equal(r.colors, direct.colors)
    np.testing.assert_array_equal(r.level, direct.level)
    assert r.ns_per_pixel_1 is None
    ctx.set_timing(scene, spec, 12.5, 7.0)
    assert (ctx.result(scene, spec).ns_per_pixel_1, ctx.result(scene, spec).ns_per_pixel_all) == (12.5, 7.0)
    assert ctx.reference(scene).spec == REFERENCE


def test_image_places_pixels_row_zero_bottom(tmp_path):
    scene = _scene()
    ctx = ReportContext(tmp_path, quick=True, scenes=[scene], modes=[])
    colors = np.arange(scene.pixel_count * 2, dtype=np.float32).reshape(-1, 2) + 1
    img = ctx.image(scene, colors)
    assert img.shape == (20, 20, 2) and img.dtype == np.float32
    row, col = divmod(int(scene.pixels[5]), 20)
    np.testing.assert_array_equal(img[row, col], colors[5])
    assert np.count_nonzero(img[..., 0]) == scene.pixel_count
    with pytest.raises(ValueError):
        ctx.image(scene, colors[:-1])


def test_figure_paths(tmp_path):
    ctx = ReportContext(tmp_path / "r", quick=True, scenes=[], modes=[])
    path = ctx.figure("speed-error-map")
    assert path == tmp_path / "r" / "figures" / "speed-error-map.png" and path.parent.is_dir()
    with pytest.raises(ValueError):
        ctx.figure("../x")


def test_peers_asked_once_per_scene_and_unavailable_reason_kept(tmp_path):
    scene = _scene()
    good, bad = _Peer("fake"), _Peer("broken", "libfake-dev not installed: apt-get install libfake-dev")
    ctx = ReportContext(tmp_path, quick=True, scenes=[scene], modes=[], peers=[good, bad])
    got = ctx.peer_results(scene)
    assert [r.spec.label for r in got] == ["fake bilinear"]
    assert ctx.peer_results(scene) is got and good.calls == bad.calls == 1
    assert ctx.peer_unavailable == {"broken": "libfake-dev not installed: apt-get install libfake-dev"}
    assert ctx.result(scene, got[0].spec) is got[0]
    with pytest.raises(KeyError):
        ctx.result(scene, ModeSpec("fake other", None, "fake"))


def test_duplicate_keys_refused(tmp_path):
    with pytest.raises(ValueError, match="scene keys"):
        ReportContext(tmp_path, quick=True, scenes=[_scene(), _scene()], modes=[])
    with pytest.raises(ValueError, match="mode labels"):
        ReportContext(tmp_path, quick=True, scenes=[], modes=[ModeSpec.of("ffm"), ModeSpec.of("ffm", M=16)])
