"""ffmip.blender.footprints against analytic projection, Blender's own
camera matrix and Cycles' own UV render pass."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import require

bpy = require("bpy")

from ffmip.blender import scene_footprints as fpm

from . import analytic

# (name, camera kwargs, render (w, h, percentage), pixel aspect (x, y))
CAMERAS = [
    ("persp_auto", dict(lens=35.0), (40, 30, 100), (1.0, 1.0)),
    ("persp_vertical_shift", dict(lens=50.0, sensor_fit="VERTICAL", shift=(0.1, -0.05)), (30, 40, 100), (1.0, 1.0)),
    ("persp_aspect_percent", dict(lens=28.0, shift=(0.0, 0.08)), (64, 40, 50), (2.0, 1.0)),
    ("persp_portrait_auto", dict(lens=40.0), (24, 40, 100), (1.0, 1.5)),
    ("ortho_horizontal_shift", dict(ortho_scale=3.0, sensor_fit="HORIZONTAL", shift=(-0.1, 0.05)), (40, 30, 100), (1.0, 1.0)),
    ("ortho_auto_aspect", dict(ortho_scale=2.5), (30, 36, 100), (1.0, 2.0)),
]


def tilted_scene(scenes, cam_kwargs, render, aspect, *, plane_kwargs=None):
    scene = bpy.context.scene
    w, h, pct = render
    scenes.set_render(scene, w, h, percentage=pct)
    scene.render.pixel_aspect_x, scene.render.pixel_aspect_y = aspect
    plane = scenes.grid_plane("plane", 6.0, 5.0, uv_scale=(1.7, 1.3), uv_offset=(-0.2, 0.1), **(plane_kwargs or {}))
    plane.location = (0.3, -0.2, 0.1)
    plane.rotation_euler = (0.35, -0.2, 0.4)
    plane.scale = (1.0, 1.2, 1.0)
    cam = scenes.add_camera(location=(0.4, -3.2, 2.6), rotation=(math.radians(52), 0.0, math.radians(4)), **cam_kwargs)
    bpy.context.view_layer.update()
    return scene, plane, cam


@pytest.mark.parametrize("name,cam_kwargs,render,aspect", CAMERAS, ids=[c[0] for c in CAMERAS])
def test_plane_matches_analytic_projection(scenes, name, cam_kwargs, render, aspect):
    scene, plane, cam = tilted_scene(scenes, cam_kwargs, render, aspect)
    fp = fpm.footprints(scene)
    w, h = render[0] * render[2] // 100, render[1] * render[2] // 100
    assert fp.quads.shape == (h, w, 4, 2) and fp.mask.shape == (h, w)
    assert fp.mask.mean() > 0.3, "the plane should fill a good part of the view"
    truth = analytic.corner_uvs(cam, plane, w, h, *aspect)
    inside = fp.mask & ~fp.clipped
    err = np.abs(fp.quads[inside] - truth[inside]).max()
    assert err < 1e-6, f"{name}: max UV error {err:.3g}"
    assert (fp.object_index[fp.mask] == 0).all() and (fp.object_index[~fp.mask] == -1).all()
    assert fp.objects == ("plane",)


@pytest.mark.parametrize("name,cam_kwargs,render,aspect", CAMERAS, ids=[c[0] for c in CAMERAS])
def test_projection_matches_blender_camera_matrix(scenes, name, cam_kwargs, render, aspect):
    scene, plane, cam = tilted_scene(scenes, cam_kwargs, render, aspect)
    dg = bpy.context.evaluated_depsgraph_get()
    rays = fpm.camera_rays(scene)
    theirs = np.array(cam.calc_matrix_camera(dg, x=rays.width, y=rays.height, scale_x=aspect[0], scale_y=aspect[1]), float)
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-2, 2, 50), rng.uniform(-2, 2, 50), rng.uniform(-20, -0.5, 50), np.ones(50)])
    ndc = lambda m: (pts @ m.T)[:, :2] / (pts @ m.T)[:, 3:]
    assert np.abs(ndc(rays.projection) - ndc(theirs)).max() < 2e-5


def test_checkerboard_scene_near_plane_crossing(scenes):
    """The paper's scene: the ground plane's triangles pass behind the camera
    and through its near plane."""
    scene = scenes.checkerboard(size=120, texture=64)
    fp = fpm.footprints(scene)
    cam = scene.camera
    plane = bpy.data.objects["ground"]
    truth = analytic.corner_uvs(cam, plane, 120, 120)
    inside = fp.mask & ~fp.clipped
    assert inside.sum() > 0.4 * fp.mask.size
    # Relative: far pixels sit 25+ tiles away.
    err = (np.abs(fp.quads[inside] - truth[inside]) / (1 + np.abs(truth[inside]))).max()
    assert err < 1e-6
    # Rows below the horizon see the plane; rows above see nothing.
    assert fp.mask[0].all() and not fp.mask[-1].any()


CYCLES_CAMERAS = [
    ("persp", dict(lens=35.0), (48, 36, 100), (1.0, 1.0), (0.45, 0.5)),
    ("ortho_shift", dict(ortho_scale=3.2, shift=(0.08, -0.05)), (48, 36, 100), (1.0, 1.0), (0.35, 0.4)),
    ("vertical_aspect_percent", dict(lens=45.0, sensor_fit="VERTICAL", shift=(0.05, 0.1)), (96, 80, 50), (1.0, 1.5),
     (0.45, 0.5)),
]


def read_exr_channels(oiio, path):
    """Every channel of an EXR by name, row 0 at the bottom (as footprints).

    Blender 4.x (and 5.x with use_exr_interleave) writes a multilayer EXR as
    one part holding all passes; Blender 5.x by default writes one part per
    pass (Combined in part 0, UV in part 1), so every subimage is read, not
    only the first."""
    inp = oiio.ImageInput.open(path)
    assert inp, oiio.geterror()
    out, sub = {}, 0
    try:
        while inp.seek_subimage(sub, 0):
            names = list(inp.spec().channelnames)
            px = inp.read_image(sub, 0, 0, len(names), "float")
            for i, n in enumerate(names):
                out[n] = px[::-1, :, i]
            sub += 1
    finally:
        inp.close()
    return out


@pytest.mark.parametrize("name,cam_kwargs,render,aspect,scale", CYCLES_CAMERAS, ids=[c[0] for c in CYCLES_CAMERAS])
def test_centre_uv_matches_cycles_uv_pass(scenes, tmp_path, name, cam_kwargs, render, aspect, scale):
    """Cycles' own UV render pass (view_layer.use_pass_uv, written to a
    32-bit float multilayer EXR with a point-like pixel filter) at interior
    pixels agrees with the rasteriser's centre UV."""
    oiio = require("OpenImageIO")
    scene, plane, cam = tilted_scene(scenes, cam_kwargs, render, aspect)
    plane.scale = (scale[0], scale[1], 1.0)  # edges in view
    bpy.context.view_layer.update()
    view_layer = scene.view_layers[0]
    assert bpy.context.view_layer == view_layer and len(scene.view_layers) == 1
    view_layer.use_pass_uv = True
    # One sample, no denoiser, the narrowest pixel filter, no motion blur:
    # Cycles then takes each pixel's UV pass from one camera ray through its
    # centre (the UV pass is the first sample's hit; more samples spread over
    # the filter, and the denoiser blends neighbours).
    scene.cycles.samples = 1
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.filter_width = 0.01
    scene.cycles.max_bounces = 0
    scene.render.use_motion_blur = False
    scene.render.film_transparent = True
    im = scene.render.image_settings
    if "media_type" in im.bl_rna.properties:  # Blender 5.x
        im.media_type = "MULTI_LAYER_IMAGE"
    im.file_format = "OPEN_EXR_MULTILAYER"
    im.color_depth = "32"
    if "use_exr_interleave" in im.bl_rna.properties:
        # Blender 5.x writes multi-part EXRs by default; 5.0.1 cannot write
        # one with a pixel aspect other than 1 ("Conflicting attributes found
        # for header :: ViewLayer.UV 'pixelAspectRatio'", then "Error writing
        # render result"). The legacy single-part layout has no such problem.
        im.use_exr_interleave = True
    path = tmp_path / "passes.exr"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    ch = read_exr_channels(oiio, str(path))
    prefix = f"{view_layer.name}.UV."
    assert {prefix + c for c in "UVA"} <= ch.keys(), f"no UV pass in the EXR; channels: {sorted(ch)}"
    uv = np.stack([ch[prefix + "U"], ch[prefix + "V"]], axis=-1)
    hit = ch[prefix + "A"]  # 1 where the camera ray hit a surface, 0 where not
    alpha = ch[f"{view_layer.name}.Combined.A"]
    assert uv.shape[:2] == (render[1] * render[2] // 100, render[0] * render[2] // 100)
    fp = fpm.footprints(scene)
    # Interior: the pixel and its 8 neighbours all see the plane (the plane
    # has one UV island, so interior pixels are away from any seam).
    m = fp.mask
    core = m.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            core &= np.roll(np.roll(m, dy, 0), dx, 1)
    core[[0, -1], :] = core[:, [0, -1]] = False
    assert core.sum() > 100
    assert np.abs(alpha[core] - 1).max() < 1e-6 and np.abs(hit[core] - 1).max() < 1e-6
    err = np.abs(uv[core] - fp.uv[core]).max()
    assert err < 1e-4, f"max centre UV difference {err:.3g}"
    # And the mask is Cycles' coverage away from the edges.
    outside = ~m
    far = outside.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            far &= np.roll(np.roll(outside, dy, 0), dx, 1)
    assert far.sum() > 100
    assert np.abs(alpha[far]).max() < 1e-6 and np.abs(hit[far]).max() < 1e-6 and not uv[far].any()


def test_subdivided_mesh(scenes):
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    mod = plane.modifiers.new("subd", "SUBSURF")
    mod.subdivision_type = "SIMPLE"
    mod.levels = mod.render_levels = 3
    fp = fpm.footprints(scene)
    assert fp.triangles == 2 * 4**3
    assert len(np.unique(fp.triangle[fp.mask])) > 20
    truth = analytic.corner_uvs(cam, plane, 40, 30)
    inside = fp.mask & ~fp.clipped
    assert np.abs(fp.quads[inside] - truth[inside]).max() < 1e-6


def test_curved_subdivision_changes_footprints(scenes):
    """Catmull-Clark on a bent grid: the evaluated (smoothed) mesh is what is
    rasterised, not the cage."""
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0), plane_kwargs=dict(nx=4, ny=4))
    for v in plane.data.vertices:
        v.co.z = 0.3 * math.sin(2 * v.co.x)
    plane.data.update()
    cage = fpm.footprints(scene)
    mod = plane.modifiers.new("subd", "SUBSURF")
    mod.levels = mod.render_levels = 2
    smooth = fpm.footprints(scene)
    assert smooth.triangles == 16 * 2 * 16 and cage.triangles == 32
    both = cage.mask & smooth.mask
    assert np.abs(cage.uv[both] - smooth.uv[both]).max() > 1e-3


def test_instanced_mesh(scenes):
    """Two collection instances of one plane: both count as that plane, each
    matching its own analytic projection."""
    scene = bpy.context.scene
    scenes.set_render(scene, 48, 24)
    coll = bpy.data.collections.new("tiles")
    tile = scenes.grid_plane("tile", 1.0, 1.0, scene=scene)
    scene.collection.objects.unlink(tile)
    coll.objects.link(tile)
    placed = []
    for k, x in enumerate((-0.7, 0.7)):
        e = bpy.data.objects.new(f"inst{k}", None)
        e.instance_type = "COLLECTION"
        e.instance_collection = coll
        e.location = (x, 0.0, 0.0)
        e.rotation_euler = (0.0, 0.0, 0.3 * (k + 1))
        scene.collection.objects.link(e)
        placed.append(e)
    cam = scenes.add_camera(location=(0, -2.5, 2.5), rotation=(math.radians(45), 0, 0), lens=30.0)
    bpy.context.view_layer.update()
    fp = fpm.footprints(scene, objects=["tile"])
    assert fp.objects == ("tile",)
    assert fp.triangles == 4
    # Which instance each visible pixel sees: triangles 0-1 the first, 2-3 the second.
    for k, e in enumerate(placed):
        _check_instance(scenes, scene, cam, fp, k, lambda proxy: setattr(proxy, "matrix_world", e.matrix_world))
    assert (fp.object_index[fp.mask] == 0).all()


def _check_instance(scenes, scene, cam, fp, k, place):
    """Instance k (triangles 2k, 2k+1) against the analytic projection of a
    real 1 x 1 plane put where place(proxy) puts it."""
    proxy = scenes.grid_plane(f"proxy{k}", 1.0, 1.0, scene=scene)
    place(proxy)
    bpy.context.view_layer.update()
    truth = analytic.corner_uvs(cam, proxy, 48, 24)
    sel = fp.mask & ~fp.clipped & (fp.triangle // 2 == k)
    assert sel.sum() > 30
    assert np.abs(fp.quads[sel] - truth[sel]).max() < 1e-6
    bpy.data.objects.remove(proxy)


def test_object_selection_and_index(scenes):
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    other = scenes.grid_plane("other", 1.0, 1.0)
    other.location = (0.3, -1.0, 1.2)
    bpy.context.view_layer.update()
    every = fpm.footprints(scene)
    assert set(every.objects) == {"plane", "other"}
    k = every.objects.index("other")
    assert (every.object_index == k).sum() > 10
    only = fpm.footprints(scene, objects=[plane])
    assert only.objects == ("plane",)
    # "other" hides part of the plane in `every`, but not in `only`.
    assert only.mask.sum() > (every.object_index == every.objects.index("plane")).sum()


def test_image_picks_targets(scenes):
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    img = scenes.image_from_array("tex", np.ones((4, 4, 4), np.float32))
    plane.data.materials.append(scenes.textured_material("m", img))
    scenes.grid_plane("plain", 1.0, 1.0).location = (0, -1, 1.5)
    bpy.context.view_layer.update()
    fp = fpm.footprints(scene, image="tex")
    assert fp.objects == ("plane",)
    unused = scenes.image_from_array("unused", np.ones((2, 2, 4), np.float32))
    with pytest.raises(fpm.FootprintError, match="uses image 'unused'"):
        fpm.footprints(scene, image=unused)


def test_empty_view_gives_all_false_mask(scenes):
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    cam.rotation_euler = (math.radians(150), 0, 0)  # looking up and away
    bpy.context.view_layer.update()
    fp = fpm.footprints(scene)
    assert fp.mask.shape == (30, 40) and not fp.mask.any()
    assert (fp.object_index == -1).all() and not fp.quads.any()


def test_scene_without_meshes(scenes):
    scene = bpy.context.scene
    scenes.set_render(scene, 8, 6)
    scenes.add_camera()
    fp = fpm.footprints(scene)
    assert not fp.mask.any() and fp.triangles == 0 and fp.objects == ()


def test_refuses_what_is_unsupported(scenes):
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (16, 12, 100), (1.0, 1.0))
    with pytest.raises(fpm.FootprintError, match="no UV map 'nope'.*'UVMap'"):
        fpm.footprints(scene, uv_map="nope")
    bare = scenes.mesh_object("bare", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)], [(0, 0)] * 3)
    bare.data.uv_layers.remove(bare.data.uv_layers[0])
    with pytest.raises(fpm.FootprintError, match="'bare' has no UV map"):
        fpm.footprints(scene)
    with pytest.raises(fpm.FootprintError, match="no object 'ghost'"):
        fpm.footprints(scene, objects=["ghost"])
    cam.data.type = "PANO"
    with pytest.raises(fpm.FootprintError, match="PANO.*perspective and orthographic"):
        fpm.footprints(scene, objects=["plane"])
    with pytest.raises(fpm.FootprintError, match="camera must be a camera"):
        fpm.footprints(scene, camera=plane)
    scene.camera = None
    with pytest.raises(fpm.FootprintError, match="no active camera"):
        fpm.footprints(scene, objects=["plane"])


def test_frame_and_animation(scenes):
    """The camera's animation is evaluated at the scene's current frame."""
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    cam.keyframe_insert("location", frame=1)
    cam.location.x += 0.5
    cam.keyframe_insert("location", frame=5)
    scene.frame_set(1)
    a = fpm.footprints(scene)
    scene.frame_set(5)
    b = fpm.footprints(scene)
    assert a.frame == 1 and b.frame == 5
    truth = analytic.corner_uvs(cam, plane, 40, 30)
    inside = b.mask & ~b.clipped
    assert np.abs(b.quads[inside] - truth[inside]).max() < 1e-6
    assert np.abs(a.uv[a.mask & b.mask] - b.uv[a.mask & b.mask]).max() > 0.05


def test_threads_give_identical_results(scenes):
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    a, b = fpm.footprints(scene, threads=1), fpm.footprints(scene, threads=3)
    assert np.array_equal(a.quads, b.quads) and np.array_equal(a.triangle, b.triangle)


def test_scene_other_than_the_active_one(scenes):
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    want = fpm.footprints(scene)
    other = bpy.data.scenes.new("other")
    other.render.resolution_x, other.render.resolution_y = 20, 10
    other.render.resolution_percentage = 100
    other.collection.objects.link(plane)
    other.collection.objects.link(cam)
    other.camera = cam
    assert bpy.context.scene == scene
    fp = fpm.footprints(other)
    assert fp.mask.shape == (10, 20) and fp.mask.any()
    assert fp.objects == ("plane",)
    assert np.array_equal(fpm.footprints(scene).quads, want.quads)


def test_hidden_for_render_is_left_out(scenes):
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    blocker = scenes.grid_plane("blocker", 1.0, 1.0)
    blocker.location = (0.3, -1.0, 1.2)
    blocker.hide_render = True
    bpy.context.view_layer.update()
    fp = fpm.footprints(scene)
    assert fp.objects == ("plane",)


def test_named_uv_map(scenes):
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    second = plane.data.uv_layers.new(name="second")
    uv = np.empty(2 * len(plane.data.loops), np.float32)
    plane.data.uv_layers["UVMap"].data.foreach_get("uv", uv)
    uv = uv.reshape(-1, 2) @ np.array([[0.0, 2.0], [-3.0, 0.0]], np.float32) + np.float32(0.25)  # rotated, scaled
    second.data.foreach_set("uv", uv.ravel())
    assert not second.active_render
    default, named = fpm.footprints(scene), fpm.footprints(scene, uv_map="second")
    inside = named.mask & ~named.clipped
    for fp, name in ((default, "UVMap"), (named, "second")):
        truth = analytic.corner_uvs(cam, plane, 40, 30, uv_map=name)
        assert np.abs(fp.quads[inside] - truth[inside]).max() < 1e-5 * (1 + np.abs(truth[inside]).max())
    assert np.abs(default.quads[inside] - named.quads[inside]).max() > 0.5


def test_scaled_and_parented_camera(scenes):
    """Camera scale does not change the view; a parent's transform does."""
    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (40, 30, 100), (1.0, 1.0))
    before = fpm.footprints(scene)
    cam.scale = (2.0, 0.5, 3.0)
    bpy.context.view_layer.update()
    assert np.abs(fpm.footprints(scene).quads - before.quads).max() < 1e-5
    rig = bpy.data.objects.new("rig", None)
    scene.collection.objects.link(rig)
    rig.scale = (1.5, 1.5, 1.5)
    rig.rotation_euler = (0.0, 0.0, 0.1)
    cam.scale = (1.0, 1.0, 1.0)
    cam.parent = rig
    bpy.context.view_layer.update()
    fp = fpm.footprints(scene)
    truth = analytic.corner_uvs(cam, plane, 40, 30)
    inside = fp.mask & ~fp.clipped
    assert inside.sum() > 100 and np.abs(fp.quads[inside] - truth[inside]).max() < 1e-6
    assert np.abs(fp.uv[fp.mask & before.mask] - before.uv[fp.mask & before.mask]).max() > 0.05


def test_geometry_nodes_instances(scenes):
    """A geometry-nodes modifier instancing a hidden plane on two points: the
    instances count as the modifier's object, each at its own place."""
    scene = bpy.context.scene
    scenes.set_render(scene, 48, 24)
    tile = scenes.grid_plane("tile", 1.0, 1.0)
    tile.hide_render = True
    tile.location = (0, 0, -5)
    host = scenes.grid_plane("host", 0.1, 0.1)
    ng = bpy.data.node_groups.new("scatter", "GeometryNodeTree")
    ng.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    ng.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    out = ng.nodes.new("NodeGroupOutput")
    line = ng.nodes.new("GeometryNodeMeshLine")
    line.inputs["Count"].default_value = 2
    line.inputs["Offset"].default_value = (1.4, 0, 0)
    info = ng.nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = tile
    inst = ng.nodes.new("GeometryNodeInstanceOnPoints")
    ng.links.new(line.outputs["Mesh"], inst.inputs["Points"])
    ng.links.new(info.outputs["Geometry"], inst.inputs["Instance"])
    ng.links.new(inst.outputs["Instances"], out.inputs[0])
    host.modifiers.new("gn", "NODES").node_group = ng
    host.location = (-0.7, 0, 0)
    cam = scenes.add_camera(location=(0, -2.5, 2.5), rotation=(math.radians(45), 0, 0), lens=30.0)
    bpy.context.view_layer.update()
    fp = fpm.footprints(scene)
    assert fp.objects == ("host",) and fp.triangles == 4  # the hidden source is left out
    assert np.array_equal(fpm.footprints(scene, objects=["host"]).quads, fp.quads)
    for k, x in enumerate((-0.7, 0.7)):
        _check_instance(scenes, scene, cam, fp, k, lambda proxy: setattr(proxy, "location", (x, 0, 0)))


def test_package_level_names(scenes):
    """ffmip.blender.footprints is the function (the module is
    scene_footprints), also after the bake module has been imported."""
    import ffmip.blender
    from ffmip.blender import bake  # noqa: F401  (imports scene_footprints)

    scene, plane, cam = tilted_scene(scenes, dict(lens=35.0), (16, 12, 100), (1.0, 1.0))
    assert callable(ffmip.blender.footprints)
    fp = ffmip.blender.footprints(scene)
    assert isinstance(fp, ffmip.blender.Footprints) and fp.mask.any()
    assert issubclass(ffmip.blender.FootprintError, ValueError)
    with pytest.raises(AttributeError):
        ffmip.blender.no_such_name
