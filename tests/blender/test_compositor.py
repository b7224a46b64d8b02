"""The compositor comparison: rendered headless, its panels checked against
ffmip.comparison's numpy versions on the same bakes."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from conftest import require

bpy = require("bpy")
oiio = require("OpenImageIO")

from ffmip import comparison
from ffmip.errors import BakeError
from ffmip.blender import bake, compositor

MODES = ["trilinear", "ffm", "reference"]


def _read_exr(path) -> np.ndarray:
    """An EXR as float32 (H, W, 4), row 0 at the bottom."""
    inp = oiio.ImageInput.open(str(path))
    try:
        return np.asarray(inp.read_image("float"), np.float32)[::-1]
    finally:
        inp.close()


@pytest.fixture
def baked(scenes, tmp_path):
    scene = scenes.checkerboard(size=24, texture=64, squares=8)
    scene.render.resolution_x = 32  # a non-square view: the layout must not assume squares
    res = bake.bake_scene(scene, out=tmp_path / "bake", image="checkerboard", modes=MODES, frames="1-2",
                          progress=False)
    return scene, res


def test_panels_match_numpy_on_the_same_bakes(baked, tmp_path):
    user_scene, res = baked
    scale = 25.0
    with warnings.catch_warnings():
        # No API that this Blender marks for removal (5.3: Scene.compositing_node_group).
        warnings.simplefilter("error", DeprecationWarning)
        scene = compositor.build_comparison(res.out, ["ffm", "trilinear", "reference"], frame=1,
                                            ab=("trilinear", "ffm"), heat_scale=scale)
        out = compositor.render_comparison(scene, tmp_path / "compare", [1, 2])
    got = {name: [_read_exr(p) for p in paths] for name, paths in out.panels.items()}
    assert sorted(got) == sorted(["ffm", "trilinear", "reference", "heat_ffm", "heat_trilinear",
                                  "ab_trilinear_ffm", "sheet"])
    assert all(len(v) == 2 for v in got.values())

    for k, frame in enumerate([1, 2]):
        baked_img = {m: _read_exr(res.out / m / f"frame_{frame:04d}.exr") for m in MODES}
        h, w = baked_img["reference"].shape[:2]
        assert (w, h) == (32, 24)
        for m in MODES:
            np.testing.assert_array_equal(got[m][k], baked_img[m])
        heats = {m: comparison.heat_map(baked_img[m], baked_img["reference"], scale) for m in ("ffm", "trilinear")}
        for m, want in heats.items():
            assert np.abs(got[f"heat_{m}"][k] - want).max() < 1e-5
            assert want[..., :3].max() > 0.5  # the modes differ from the reference somewhere: a real heat map
        want_ab = comparison.split_ab(baked_img["trilinear"], baked_img["ffm"])
        np.testing.assert_allclose(got["ab_trilinear_ffm"][k], want_ab, atol=1e-6)
        layout = comparison.SheetLayout(w, h, 3)
        want_sheet = layout.assemble([baked_img["ffm"], baked_img["trilinear"], baked_img["reference"]],
                                     [heats["ffm"], heats["trilinear"], None])
        assert got["sheet"][k].shape == want_sheet.shape
        assert np.abs(got["sheet"][k] - want_sheet).max() < 1e-5

    # The user's scene is untouched: no compositor tree was made for it.
    assert user_scene.name != compositor.SCENE_NAME
    assert not user_scene.get(compositor.OWNED)
    if hasattr(user_scene, "compositor_effects"):
        assert len(user_scene.compositor_effects) == 0
    elif bpy.app.version >= (5, 0, 0):
        assert user_scene.compositing_node_group is None
    else:
        assert user_scene.node_tree is None


def test_rebuild_replaces_only_ours(baked):
    _, res = baked
    compositor.build_comparison(res.out, ["ffm", "reference"], frame=1)
    scenes_before, images_before = len(bpy.data.scenes), len(bpy.data.images)
    user_image = bpy.data.images.new("FFMIP ffm user copy", 4, 4)  # a user's image with our prefix stays
    compositor.build_comparison(res.out, ["ffm", "reference"], frame=1)
    assert len(bpy.data.scenes) == scenes_before
    assert len(bpy.data.images) == images_before + 1
    assert bpy.data.images.get(user_image.name) is not None


def test_refuses_a_user_scene_of_that_name(baked):
    _, res = baked
    bpy.data.scenes.new(compositor.SCENE_NAME)
    with pytest.raises(BakeError, match="not made by ffmip"):
        compositor.build_comparison(res.out, ["ffm", "reference"], frame=1)


@pytest.mark.parametrize("kwargs, message", [
    ({"modes": ["ewa"]}, "no bake of mode 'ewa'"),
    ({"modes": []}, "at least one mode"),
    ({"modes": ["ffm"], "ab": ("ffm", "ewa")}, "A/B split"),
    ({"modes": ["ffm"], "heat_scale": 0.0}, "heat_scale"),
    ({"modes": ["ffm"], "frame": 7}, "frame 7"),
])
def test_bad_requests_are_refused_clearly(baked, kwargs, message):
    _, res = baked
    kwargs = {"frame": 1, **kwargs}
    with pytest.raises(BakeError, match=message):
        compositor.build_comparison(res.out, **kwargs)


def test_baked_modes_lists_the_folders_with_stats(baked):
    _, res = baked
    assert compositor.baked_modes(res.out) == sorted(MODES)
