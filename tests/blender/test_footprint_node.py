"""The Footprint Texture node and Apply/Remove: renders show the bake, and
removing ours restores each material exactly."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
from conftest import require

bpy = require("bpy")
oiio = require("OpenImageIO")

from ffmip import bake as writer
from ffmip.blender import bake, footprint_node, materials
from ffmip.blender import scene_footprints as fpm

MODES = ["trilinear", "ffm"]
# (id, camera kwargs, render (w, h, percentage), pixel aspect (x, y)); every
# case shifts the camera and renders a non-square frame.
CAMERAS = [
    ("auto", dict(lens=40.0, shift=(0.1, -0.05)), (48, 32, 100), (1.0, 1.0)),
    ("vertical_aspect", dict(lens=50.0, sensor_fit="VERTICAL", shift=(-0.08, 0.06)), (48, 32, 100), (1.3, 1.0)),
    ("horizontal_percent", dict(lens=30.0, sensor_fit="HORIZONTAL", shift=(0.05, 0.1)), (64, 40, 75), (1.0, 1.6)),
    ("ortho", dict(ortho_scale=4.0, shift=(0.1, 0.0)), (40, 48, 100), (1.0, 1.0)),
]


def _scene(scenes, cam_kwargs=None, render=(48, 32, 100), aspect=(1.0, 1.0)):
    """A tilted plane with a random texture, an emission material and a
    camera that sees part of it (so the mask has both values)."""
    scene = scenes.reset()
    w, h, pct = render
    scenes.set_render(scene, w, h, percentage=pct, samples=1)
    scene.render.pixel_aspect_x, scene.render.pixel_aspect_y = aspect
    texels = np.random.default_rng(7).random((64, 64, 4)).astype(np.float32)
    img = scenes.image_from_array("texture", texels)
    mat = scenes.textured_material("material", img)
    plane = scenes.grid_plane("plane", 4.0, 3.0, material=mat)
    plane.rotation_euler = (math.radians(50), 0.0, math.radians(15))
    scenes.add_camera(location=(0.3, -5.0, 3.2), rotation=(math.radians(60), 0.0, 0.0),
                      **(cam_kwargs if cam_kwargs is not None else CAMERAS[0][1]))
    bpy.context.view_layer.update()
    return scene, img, mat


def _render(scene, path):
    """Cycles CPU, 1 sample through each pixel centre, no denoiser: (H, W, 4) float32, row 0 at the bottom."""
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 1
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.filter_width = 0.01
    scene.render.film_transparent = True  # alpha: where a surface was hit
    im = scene.render.image_settings
    im.file_format = "OPEN_EXR"
    im.color_depth = "32"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return _read(path)


def _read(path):
    inp = oiio.ImageInput.open(str(path))
    assert inp, oiio.geterror()
    try:
        return inp.read_image("float")[::-1]
    finally:
        inp.close()


def _bake(scene, img, out, frames=None):
    return bake.bake_scene(scene, out=out, image=img, modes=MODES, frames=frames, progress=False)


@pytest.mark.parametrize("lookup", ["SCREEN", "CAMERA"])
@pytest.mark.parametrize("name,cam_kwargs,render,aspect", CAMERAS, ids=[c[0] for c in CAMERAS])
def test_render_shows_the_bake(scenes, tmp_path, name, cam_kwargs, render, aspect, lookup):
    scene, img, _ = _scene(scenes, cam_kwargs, render, aspect)
    res = _bake(scene, img, tmp_path / "bake")
    m = res.mask
    assert 0.2 < m.mean() < 0.95
    for mode in MODES:
        done = materials.apply(scene, out=tmp_path / "bake", image=img, lookup=lookup, show=mode)
        assert done.materials == ["material"] and not done.skipped
        got = _render(scene, tmp_path / f"{mode}.exr")
        assert got.shape == res.last[mode].shape
        err = np.abs(got[..., :3] - res.last[mode][..., :3])[m].max()
        assert err <= 1e-6, f"{name}, {lookup}, {mode}: max error {err:.3g} on {m.sum()} masked pixels"
    other = np.abs(res.last["ffm"][..., :3] - res.last["trilinear"][..., :3])[m].max()
    assert other > 1e-3, "the modes must differ, or the test could not tell which one shows"


def test_camera_lookup_from_another_camera(scenes, tmp_path):
    """Rendered from a second camera, each pixel shows the bake texel where
    the bake camera saw the same point of the plane."""
    scene, img, _ = _scene(scenes)
    bake_cam = scene.camera
    res = _bake(scene, img, tmp_path / "bake")
    mapping = footprint_node.camera_reprojection(scene, bake_cam)
    other = bpy.data.objects.new("Other", bpy.data.cameras.new("Other"))
    scene.collection.objects.link(other)
    other.location, other.rotation_euler = (-0.6, -4.5, 3.6), (math.radians(55), 0.0, math.radians(-8))
    other.data.lens = 45.0
    bpy.context.view_layer.update()
    materials.apply(scene, out=tmp_path / "bake", image=img, camera=bake_cam, lookup="CAMERA", show="ffm")
    scene.camera = other
    got = _render(scene, tmp_path / "other.exr")

    # Where each of the other camera's pixel centres meets the plane, in the bake camera's space.
    rays = fpm.camera_rays(scene, other)
    h, w = rays.height, rays.width
    jj, ii = np.mgrid[0:h, 0:w]
    origin, direction = rays.ray(ii + 0.5, jj + 0.5)
    cam_to_world = np.linalg.inv(rays.world_to_camera)
    plane = np.array(bpy.data.objects["plane"].matrix_world)
    normal, centre = plane[:3, 2], plane[:3, 3]
    o = origin @ cam_to_world[:3, :3].T + cam_to_world[:3, 3]
    d = direction @ cam_to_world[:3, :3].T
    t = ((centre - o) @ normal) / (d @ normal)
    world = o + t[..., None] * d
    to_bake = np.linalg.inv(np.array(bake_cam.matrix_world))
    bake_space = world @ to_bake[:3, :3].T + to_bake[:3, 3]
    uv = mapping.uv(bake_space) * np.array([res.mask.shape[1], res.mask.shape[0]])
    col, row = np.floor(uv[..., 0]).astype(int), np.floor(uv[..., 1]).astype(int)
    inside = (col >= 0) & (col < res.mask.shape[1]) & (row >= 0) & (row < res.mask.shape[0])
    # Away from texel edges (float32 in the shader) and from the plane's own edges.
    clear = inside & (np.abs(uv - np.round(uv)).min(-1) > 1e-3) & (got[..., 3] > 0.5)
    seen = clear.copy()
    seen[clear] = res.mask[row[clear], col[clear]]
    assert seen.sum() > 100
    want = res.last["ffm"][row[seen], col[seen], :3]
    err = np.abs(got[seen, :3] - want).max()
    assert err <= 1e-6, f"max error {err:.3g} on {seen.sum()} pixels"


def test_show_original_renders_as_before(scenes, tmp_path):
    scene, img, _ = _scene(scenes)
    before = _render(scene, tmp_path / "before.exr")
    res = _bake(scene, img, tmp_path / "bake")
    materials.apply(scene, out=tmp_path / "bake", image=img, show="original")
    assert np.array_equal(_render(scene, tmp_path / "original.exr"), before)
    # Where the bake saw nothing (alpha 0), a baked mode keeps the original too.
    materials.apply(scene, out=tmp_path / "bake", image=img, show="ffm")
    after = _render(scene, tmp_path / "ffm.exr")
    assert np.array_equal(after[~res.mask], before[~res.mask])
    assert not np.array_equal(after[res.mask], before[res.mask])


def test_frame_range_uses_an_image_sequence(scenes, tmp_path):
    scene, img, _ = _scene(scenes)
    cam = scene.camera
    cam.keyframe_insert("location", frame=2)
    cam.location.x += 0.4
    cam.keyframe_insert("location", frame=3)
    res = {f: _bake(scene, img, tmp_path / f"single{f}", frames=str(f)) for f in (2, 3)}
    _bake(scene, img, tmp_path / "bake", frames="2-3")
    done = materials.apply(scene, out=tmp_path / "bake", image=img, show="ffm")
    assert done.frames == [2, 3] and not done.notes
    baked = bpy.data.images["FFMIP ffm"]
    assert baked.source == "SEQUENCE" and baked.colorspace_settings.name == "Non-Color"
    for frame in (3, 2):
        scene.frame_set(frame)
        got = _render(scene, tmp_path / f"frame{frame}.exr")
        m = res[frame].mask
        err = np.abs(got[..., :3] - res[frame].last["ffm"][..., :3])[m].max()
        assert err <= 1e-6, f"frame {frame}: max error {err:.3g}"
    # Frames baked with gaps: said, not hidden.
    _bake(scene, img, tmp_path / "gaps", frames="1-5:2")
    notes = materials.apply(scene, out=tmp_path / "gaps", image=img).notes
    assert notes and notes[0].startswith("ffm: no bake for frames 2, 4 between 1 and 5")


RENDER_WITHOUT_FFMIP = """
import sys
sys.modules["ffmip"] = None  # the farm has no ffmip: the file must render on its own
import bpy
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
bpy.context.scene.render.filepath = sys.argv[2]
bpy.ops.render.render(write_still=True)
"""


def test_saved_file_renders_the_bake_without_ffmip(scenes, tmp_path):
    scene, img, _ = _scene(scenes)
    res = _bake(scene, img, tmp_path / "bake")
    materials.apply(scene, out=tmp_path / "bake", image=img, lookup="CAMERA", show="ffm")
    _render(scene, tmp_path / "here.exr")  # sets the render settings the file keeps
    blend = tmp_path / "shot" / "scene.blend"
    blend.parent.mkdir()
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    assert bpy.data.images["FFMIP ffm"].filepath.startswith("//"), "bake images travel with the .blend by relative path"
    run = subprocess.run([sys.executable, "-c", RENDER_WITHOUT_FFMIP, str(blend), str(tmp_path / "farm.exr")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    got = _read(tmp_path / "farm.exr")
    err = np.abs(got[..., :3] - res.last["ffm"][..., :3])[res.mask].max()
    assert err <= 1e-6, f"max error {err:.3g}"


# ---- Remove restores the material --------------------------------------------------


def _rna(struct, depth=0):
    """Every property of an RNA struct as plain values: ID pointers by
    name, other pointers one level down, collections left out."""
    out = {}
    for p in struct.bl_rna.properties:
        if p.identifier in ("rna_type", "dimensions") or p.type == "COLLECTION":
            continue
        v = getattr(struct, p.identifier)
        if p.type == "POINTER":
            if v is None or isinstance(v, bpy.types.ID) or hasattr(v, "name") and isinstance(v, bpy.types.Node):
                v = getattr(v, "name", None)
            elif depth < 2:
                v = _rna(v, depth + 1)
            else:
                continue
        elif getattr(p, "is_array", False) or p.type == "ENUM" and p.is_enum_flag:
            v = tuple(v) if not isinstance(v, set) else sorted(v)
        out[p.identifier] = v
    return out


def _snapshot(material):
    tree = material.node_tree

    def sockets(ss):
        return [(s.identifier, s.name, s.enabled, s.hide, tuple(s.default_value) if hasattr(s, "default_value")
                 and hasattr(s.default_value, "__len__") else getattr(s, "default_value", None)) for s in ss]

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # 5.x: Material.use_nodes goes away in 6.0
        props = _rna(material)
    return {
        "material": props,
        "nodes": [(n.name, n.bl_idname, _rna(n), dict(n.items()), sockets(n.inputs), sockets(n.outputs)) for n in tree.nodes],
        "links": sorted((l.from_node.name, l.from_socket.identifier, l.to_node.name, l.to_socket.identifier, l.is_muted)
                        for l in tree.links),
        "active": tree.nodes.active.name if tree.nodes.active else None,
    }


def _busy_material(scenes, img):
    """The scene's material with more going on: the texture's Color feeds two
    nodes (one link muted), a second texture node, a user node with an FFMIP name."""
    mat = bpy.data.materials["material"]
    nt = mat.node_tree
    tex = next(n for n in nt.nodes if n.type == "TEX_IMAGE")
    gamma = nt.nodes.new("ShaderNodeGamma")
    nt.links.new(tex.outputs["Color"], gamma.inputs["Color"]).is_muted = True
    second = nt.nodes.new("ShaderNodeTexImage")
    second.image = img
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    nt.links.new(second.outputs["Color"], footprint_node.socket(mix.inputs, "A_Color"))
    user = nt.nodes.new("ShaderNodeValue")
    user.name = "FFMIP mine"
    nt.nodes.active = gamma
    return mat


def test_remove_restores_every_node_property_and_link(scenes, tmp_path):
    scene, img, _ = _scene(scenes)
    mat = _busy_material(scenes, img)
    _bake(scene, img, tmp_path / "bake")
    before = _snapshot(mat)
    n_nodes = len(mat.node_tree.nodes)
    first = materials.apply(scene, out=tmp_path / "bake", image=img, lookup="CAMERA")
    ours = [n for n in mat.node_tree.nodes if n.get("ffmip_owned")]
    assert first.materials == ["material"] and ours and all(n.name.startswith("FFMIP ") for n in ours)
    assert {n["ffmip_source"] for n in ours} == {"Image Texture", "Image Texture.001"}  # both originals
    assert sum(n.type == "TEX_IMAGE" for n in ours) == 2 * len(MODES)
    # A re-run replaces only ours.
    materials.apply(scene, out=tmp_path / "bake", image=img, lookup="SCREEN")
    assert len(mat.node_tree.nodes) == n_nodes + len(ours)
    assert "FFMIP mine" in mat.node_tree.nodes
    assert materials.remove() == ["material"]
    assert _snapshot(mat) == before
    assert materials.remove() == []


def test_reapply_updates_the_group_for_a_changed_camera(scenes, tmp_path):
    scene, img, _ = _scene(scenes)
    _bake(scene, img, tmp_path / "bake")
    materials.apply(scene, out=tmp_path / "bake", image=img)
    group = footprint_node.find_group()
    before = footprint_node.group_reprojection(group)
    scene.camera.data.shift_x += 0.2
    scene.render.resolution_percentage = 50
    materials.apply(scene, out=tmp_path / "bake", image=img)
    assert footprint_node.find_group() == group and len([g for g in bpy.data.node_groups if g.get("ffmip_owned")]) == 1
    after = footprint_node.group_reprojection(group)
    want = footprint_node.camera_reprojection(scene)
    assert after != before
    assert np.allclose(after.scale, want.scale, rtol=1e-6) and np.allclose(after.offset, want.offset, rtol=1e-6)
    # A user's group with our name is never taken for ours.
    scenes.reset()
    bpy.data.node_groups.new(footprint_node.GROUP_NAME, "ShaderNodeTree")
    assert footprint_node.find_group() is None


def test_group_constants_map_camera_ray_pixel_centres(scenes):
    for name, cam_kwargs, render, aspect in CAMERAS:
        scene, _, _ = _scene(scenes, cam_kwargs, render, aspect)
        scene.camera.scale = (2.0, 0.5, 1.5)  # the Object output divides by it; the view ignores it
        bpy.context.view_layer.update()
        mapping = footprint_node.camera_reprojection(scene)
        rays = fpm.camera_rays(scene)
        jj, ii = np.mgrid[0:rays.height, 0:rays.width]
        origin, direction = rays.ray(ii + 0.5, jj + 0.5)
        point = (origin + 0.37 * direction) / np.array(scene.camera.scale)  # camera space -> Object output
        want = np.stack([(ii + 0.5) / rays.width, (jj + 0.5) / rays.height], axis=-1)
        # float32 camera settings; a texel is 1/48 wide here.
        assert np.abs(mapping.uv(point) - want).max() < 1e-6, name


def test_bad_input_gives_clear_errors(scenes, tmp_path):
    scene, img, _ = _scene(scenes)
    with pytest.raises(writer.BakeError, match="no bake folder"):
        materials.apply(scene, out=tmp_path / "missing", image=img)
    _bake(scene, img, tmp_path / "bake")
    with pytest.raises(writer.BakeError, match="has no frame_NNNN.exr for \\['ffm_adaptive'\\]"):
        materials.apply(scene, out=tmp_path / "bake", image=img, modes="ffm_adaptive")
    with pytest.raises(writer.BakeError, match="show must be one of"):
        materials.apply(scene, out=tmp_path / "bake", image=img, show="ewa")
    with pytest.raises(writer.BakeError, match="lookup must be one of"):
        materials.apply(scene, out=tmp_path / "bake", image=img, lookup="WINDOW")
    other = bpy.data.materials.new("other")
    if bpy.app.version < (5, 0, 0):  # node materials are the only kind from 5.0 on
        other.use_nodes = True
    assert materials.apply(scene, out=tmp_path / "bake", image=img, materials=["other"]).skipped == [
        ("other", "does not use 'texture'")]
    with pytest.raises(writer.BakeError, match="materials: no material 'nope'"):
        materials.apply(scene, out=tmp_path / "bake", image=img, materials=["nope"])
    scene.camera.data.type = "PANO"
    with pytest.raises(fpm.FootprintError, match="only perspective and orthographic"):
        materials.apply(scene, out=tmp_path / "bake", image=img)


# ---- Operators ---------------------------------------------------------------------


@pytest.fixture
def operators():
    from ffmip.ui.operators import apply_to_materials

    for cls in apply_to_materials.classes:
        bpy.utils.register_class(cls)
    yield bpy.ops.ffmip
    for cls in reversed(apply_to_materials.classes):
        bpy.utils.unregister_class(cls)


def test_operators_apply_set_the_filter_and_remove_restores_it(scenes, tmp_path, operators, capsys):
    scene, img, mat = _scene(scenes)
    _bake(scene, img, tmp_path / "bake")
    before = _snapshot(mat)
    scene.cycles.filter_width = 1.5
    assert operators.apply_to_materials(out=str(tmp_path / "bake"), image=img.name, lookup="CAMERA") == {"FINISHED"}
    assert scene.cycles.filter_width == pytest.approx(materials.EXACT_FILTER_WIDTH)
    assert "1.5 -> 0.01 px" in capsys.readouterr().out
    assert footprint_node.find_group().nodes[footprint_node.CAMERA_NODE].object == scene.camera
    assert operators.remove_from_materials() == {"FINISHED"}
    assert scene.cycles.filter_width == pytest.approx(1.5) and _snapshot(mat) == before

    # Not setting it: the width stays and the report says what it does.
    assert operators.apply_to_materials(out=str(tmp_path / "bake"), image=img.name, set_filter_width=False) == {"FINISHED"}
    assert scene.cycles.filter_width == pytest.approx(1.5)
    assert "blends neighbouring bake texels" in capsys.readouterr().out

    with pytest.raises(RuntimeError, match="no bake folder"):
        operators.apply_to_materials(out=str(tmp_path / "nowhere"), image=img.name)
    with pytest.raises(RuntimeError, match="No image"):
        operators.apply_to_materials(out=str(tmp_path / "bake"))


@pytest.mark.slow
def test_eevee_shows_the_bake(scenes, tmp_path):
    """Smoke test: EEVEE (software OpenGL here) finds the right texel in
    each pixel, up to its half-float rounding."""
    scene, img, _ = _scene(scenes)
    res = _bake(scene, img, tmp_path / "bake")
    materials.apply(scene, out=tmp_path / "bake", image=img, lookup="CAMERA", show="ffm")
    scene.render.engine = "BLENDER_EEVEE_NEXT" if bpy.app.version < (5, 0, 0) else "BLENDER_EEVEE"
    scene.render.filter_size = 0.01
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(tmp_path / "eevee.exr")
    bpy.ops.render.render(write_still=True)
    got = _read(tmp_path / "eevee.exr")
    m = res.mask
    rel = np.abs(got[..., :3] - res.last["ffm"][..., :3])[m] / np.maximum(res.last["ffm"][..., :3][m], 1e-3)
    # Half floats keep 11 bits (relative steps of 2^-11 to 2^-10); a neighbouring texel would be far off.
    assert rel.max() < 4e-3, f"max relative error {rel.max():.2g}"
