"""Scene builders, in memory with bpy: the paper's checkerboard plane and the
other test scenes. ``blend_scenes/build.py`` saves them as .blend files;
``python -m ffmip demo`` and the tests build them directly.

Each builder empties the current file first (``reset()``) and returns the
scene. Geometry is made from raw vertex lists (no operators), so the same
code runs in Blender 4.2 to 5.3, with or without a window.
"""

from __future__ import annotations

import math

import bpy
import numpy as np

from .. import synthetic


def reset():
    """Start from an empty file (factory settings, no objects)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    return scene


def image_from_array(name: str, texels: np.ndarray, *, linear: bool = True, pack: bool = True):
    """A float ``bpy.types.Image`` holding ``texels`` (H, W, 4) scene-linear,
    row 0 at the bottom; packed into the .blend so it travels with it."""
    h, w = texels.shape[:2]
    rgba = np.ones((h, w, 4), np.float32)
    rgba[:, :, : texels.shape[2]] = texels[:, :, :4]
    img = bpy.data.images.new(name, w, h, alpha=True, float_buffer=True)
    img.colorspace_settings.name = "Linear Rec.709" if linear else "sRGB"
    img.pixels.foreach_set(rgba.ravel())
    if pack:
        img.pack()
    return img


def _new_material(name: str):
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):  # node materials are the only kind from 5.0 on
        mat.use_nodes = True
    return mat


def textured_material(name: str, image, *, uv_map: str | None = None, extension: str = "REPEAT", emission: bool = True):
    """A material that shows ``image`` through UV: an emission shader (so the
    render shows the texture unlit), Image Texture with ``extension``."""
    mat = _new_material(name)
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.extension = extension
    tex.interpolation = "Closest"
    if uv_map is not None:
        uvn = nt.nodes.new("ShaderNodeUVMap")
        uvn.uv_map = uv_map
        nt.links.new(uvn.outputs["UV"], tex.inputs["Vector"])
    shader = nt.nodes.new("ShaderNodeEmission" if emission else "ShaderNodeBsdfDiffuse")
    nt.links.new(tex.outputs["Color"], shader.inputs["Color"])
    nt.links.new(shader.outputs[0], out.inputs["Surface"])
    return mat


def mesh_object(name: str, verts, faces, uvs, *, scene=None, uv_name: str = "UVMap", material=None):
    """A mesh object from vertex positions, faces (vertex index lists) and
    per-face-corner UVs (one (u, v) per corner, faces in order)."""
    scene = scene or bpy.context.scene
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(map(float, v)) for v in verts], [], [tuple(int(i) for i in f) for f in faces])
    layer = me.uv_layers.new(name=uv_name)
    flat = np.asarray(uvs, np.float32).reshape(-1)
    if flat.size != 2 * len(me.loops):
        raise ValueError(f"need {len(me.loops)} UVs (one per face corner), got {flat.size // 2}")
    layer.data.foreach_set("uv", flat)
    me.update()
    ob = bpy.data.objects.new(name, me)
    scene.collection.objects.link(ob)
    if material is not None:
        me.materials.append(material)
    return ob


def grid_plane(name: str, size_x: float, size_y: float, *, nx: int = 1, ny: int = 1, uv_scale=(1.0, 1.0),
               uv_offset=(0.0, 0.0), scene=None, material=None):
    """A plane on z = 0 centred at the origin, nx x ny quads, UV affine in
    position: u = uv_offset[0] + uv_scale[0] * (x / size_x + 0.5), likewise v."""
    xs = np.linspace(-size_x / 2, size_x / 2, nx + 1)
    ys = np.linspace(-size_y / 2, size_y / 2, ny + 1)
    verts = [(x, y, 0.0) for y in ys for x in xs]
    faces = _grid_faces(nx, ny)
    uvs = [(uv_offset[0] + uv_scale[0] * (verts[v][0] / size_x + 0.5), uv_offset[1] + uv_scale[1] * (verts[v][1] / size_y + 0.5))
           for f in faces for v in f]
    return mesh_object(name, verts, faces, uvs, scene=scene, material=material)


def _grid_faces(nx: int, ny: int) -> list[tuple[int, int, int, int]]:
    """Quads of a vertex grid (nx + 1) wide and (ny + 1) high, row by row,
    counter-clockwise."""
    return [(k, k + 1, k + nx + 2, k + nx + 1) for j in range(ny) for k in range(j * (nx + 1), j * (nx + 1) + nx)]


def add_camera(name: str = "Camera", *, location=(0, 0, 0), rotation=(0, 0, 0), lens: float | None = None,
               angle_deg: float | None = None, ortho_scale: float | None = None, sensor_fit: str = "AUTO",
               shift=(0.0, 0.0), clip=(0.01, 1000.0), scene=None):
    """A camera object, made the scene's camera. Perspective unless
    ``ortho_scale`` is given; the field of view from ``lens`` (mm) or
    ``angle_deg`` (across the fitted sensor side)."""
    scene = scene or bpy.context.scene
    cam = bpy.data.cameras.new(name)
    if ortho_scale is not None:
        cam.type = "ORTHO"
        cam.ortho_scale = ortho_scale
    elif angle_deg is not None:
        cam.angle = math.radians(angle_deg)
    elif lens is not None:
        cam.lens = lens
    cam.sensor_fit = sensor_fit
    cam.shift_x, cam.shift_y = shift
    cam.clip_start, cam.clip_end = clip
    ob = bpy.data.objects.new(name, cam)
    scene.collection.objects.link(ob)
    ob.location = location
    ob.rotation_euler = rotation
    scene.camera = ob
    return ob


def set_render(scene, width: int, height: int, *, percentage: int = 100, samples: int = 4):
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = percentage
    scene.render.engine = "CYCLES"
    scene.cycles.samples = samples
    scene.cycles.device = "CPU"
    scene.view_settings.view_transform = "Standard"


# ---- The paper's scenes ------------------------------------------------------------------


# The checkerboard scene's geometry, shared with ffmip.synthetic.plane_view so
# that the Blender view and the analytic one can be compared.
CHECKER_VIEW = dict(fov_deg=60.0, pitch_deg=20.0, camera_height=0.15, tile=1.0, max_distance=40.0)


def checkerboard(*, size: int = 600, texture: int = 1024, squares: int = 16, extent: float = 80.0):
    """The paper's scene: a ``texture``-square checkerboard (``squares``
    squares a side) repeated on a large ground plane seen at a grazing angle
    by a ``size`` x ``size`` camera (60 degree field of view, 20 degrees below
    the horizon, 0.15 units above the plane; one texture tile per unit), as
    :func:`ffmip.synthetic.plane_view` models it analytically."""
    scene = reset()
    set_render(scene, size, size)
    v = CHECKER_VIEW
    img = image_from_array("checkerboard", synthetic.checkerboard(texture, squares))
    mat = textured_material("checkerboard", img)
    # u = x / tile + 0.5 and v = y / tile, as in plane_view.
    grid_plane("ground", extent, extent, uv_scale=(extent, extent), uv_offset=(0.5 - extent / 2, -extent / 2), material=mat)
    add_camera(location=(0, 0, v["camera_height"]), rotation=(math.radians(90 - v["pitch_deg"]), 0, 0),
               angle_deg=v["fov_deg"], clip=(0.001, v["max_distance"]))
    return scene


def _view_camera(scene, *, height: float, pitch_deg: float, fov_deg: float, clip_end: float, yaw_deg: float = 0.0):
    return add_camera(location=(0, 0, height), rotation=(math.radians(90 - pitch_deg), 0, math.radians(yaw_deg)),
                      angle_deg=fov_deg, clip=(0.001, clip_end), scene=scene)


# ---- The map scene: a 2048 x 2048 photographic texture -------------------------------------

PHOTO_NAMES = ("city", "courtyard", "forest", "interior", "night", "studio", "sunrise", "sunset")


def photo_mosaic() -> np.ndarray:
    """A 2048 x 2048 texture made of real photographs: the eight 1024 x 512
    world HDRIs that Blender ships in ``datafiles/studiolights/world`` (CC0,
    Greg Zaal / Poly Haven; see the ``license.txt`` beside them), laid out two
    across and four down. Each photograph is scaled so its 99.5th-percentile
    luminance is 1 and clipped to [0, 1] (scene-linear), so the mosaic reads
    like an ordinary photographic texture rather than a light probe.
    float32 (2048, 2048, 4), row 0 at the bottom."""
    import os

    folder = bpy.utils.system_resource("DATAFILES", path="studiolights/world")
    tiles = []
    for name in PHOTO_NAMES:
        path = os.path.join(folder, name + ".exr")
        if not os.path.isfile(path):
            raise FileNotFoundError(f"Blender's studio light {path} is missing; the map scene needs it")
        img = bpy.data.images.load(path, check_existing=False)
        try:
            w, h = img.size
            px = np.empty(w * h * img.channels, np.float32)
            img.pixels.foreach_get(px)
            px = px.reshape(h, w, img.channels)[..., :3]
        finally:
            bpy.data.images.remove(img)
        if (w, h) != (1024, 512):  # pragma: no cover - Blender has shipped 1024 x 512 since 2.80
            raise ValueError(f"{path} is {w}x{h}, expected 1024x512")
        lum = px @ np.array([0.2126, 0.7152, 0.0722], np.float32)
        px = np.clip(px / max(float(np.percentile(lum, 99.5)), 1e-6), 0.0, 1.0)
        tiles.append(px)
    rows = [np.concatenate(tiles[2 * r : 2 * r + 2], axis=1) for r in range(4)]
    rgb = np.concatenate(rows[::-1], axis=0)  # first pair at the top
    out = np.ones((2048, 2048, 4), np.float32)
    out[..., :3] = rgb
    return out


def map_plane(*, size: int = 600, tile: float = 4.0, extent: float = 80.0):
    """The paper's map scene: the 2048 x 2048 photographic mosaic (one copy per
    ``tile`` units, repeated) on the ground plane, seen as in the
    checkerboard scene."""
    scene = reset()
    set_render(scene, size, size)
    v = CHECKER_VIEW
    img = image_from_array("map", photo_mosaic())
    mat = textured_material("map", img)
    n = extent / tile
    grid_plane("ground", extent, extent, uv_scale=(n, n), uv_offset=(0.5 - n / 2, -n / 2), material=mat)
    _view_camera(scene, height=v["camera_height"] * tile, pitch_deg=v["pitch_deg"], fov_deg=v["fov_deg"],
                 clip_end=v["max_distance"])
    return scene


# ---- Tunnel and sphere ---------------------------------------------------------------------


def tunnel(*, size: int = 600, texture: int = 1024, radius: float = 1.0, length: float = 60.0, segments: int = 64,
           rings: int = 60, repeat=(4.0, 30.0)):
    """A checkerboard-lined tunnel (the inside of a cylinder along +y) seen
    from its axis: every direction is a different footprint anisotropy.
    UV: u around (``repeat[0]`` tiles), v along (``repeat[1]`` tiles)."""
    scene = reset()
    set_render(scene, size, size)
    img = image_from_array("checkerboard", synthetic.checkerboard(texture, 16))
    mat = textured_material("checkerboard", img)
    verts, faces, uvs = [], [], []
    for j in range(rings + 1):
        for i in range(segments + 1):  # the seam column is duplicated so u runs 0..1
            a = 2 * math.pi * i / segments
            verts.append((radius * math.cos(a), length * j / rings, radius * math.sin(a)))
    for j in range(rings):
        for i in range(segments):
            k = j * (segments + 1) + i
            f = (k, k + segments + 1, k + segments + 2, k + 1)  # facing the axis
            faces.append(f)
            for q in f:
                jj, ii = divmod(q, segments + 1)
                uvs.append((repeat[0] * ii / segments, repeat[1] * jj / rings))
    mesh_object("tunnel", verts, faces, uvs, scene=scene, material=mat)
    add_camera(location=(0.15, 0.0, -0.2), rotation=(math.radians(90), 0, math.radians(-8)), angle_deg=70.0,
               clip=(0.001, length * 2), scene=scene)
    return scene


def uv_sphere_mesh(name: str, radius: float, segments: int, rings: int, scene=None, material=None):
    """A UV sphere with a latitude-longitude UV map (u around from -y, v from
    the south pole); the seam's vertices are doubled so u runs 0..1."""
    verts = []
    for j in range(rings + 1):
        th = math.pi * j / rings - math.pi / 2
        for i in range(segments + 1):
            ph = 2 * math.pi * i / segments
            verts.append((radius * math.cos(th) * math.sin(ph), -radius * math.cos(th) * math.cos(ph), radius * math.sin(th)))
    faces = _grid_faces(segments, rings)
    uvs = [((q % (segments + 1)) / segments, (q // (segments + 1)) / rings) for f in faces for q in f]
    return mesh_object(name, verts, faces, uvs, scene=scene, material=material)


def sphere(*, size: int = 600, texture: int = 1024, segments: int = 128, rings: int = 64):
    """A sphere with a lat-long photograph-like texture (value noise) and the
    checkerboard's grid lines, seen from outside: footprints from isotropic
    at the centre to strongly anisotropic at the silhouette, and the UV seam
    in view."""
    scene = reset()
    set_render(scene, size, size)
    tex = synthetic.value_noise(texture, seed=5)
    tex[..., :3] *= 0.6 + 0.4 * synthetic.checkerboard(texture, 32)[..., :3]
    img = image_from_array("sphere", tex)
    uv_sphere_mesh("sphere", 1.0, segments, rings, scene=scene, material=textured_material("sphere", img))
    add_camera(location=(-0.9, -3.2, 0.6), rotation=(math.radians(80), 0, math.radians(-15)), angle_deg=45.0,
               clip=(0.01, 100.0), scene=scene)
    return scene


# ---- Camera animation -------------------------------------------------------------------------


def camera_animation(*, size: int = 600, texture: int = 1024, frames: int = 48):
    """The checkerboard plane with the camera gliding forward, turning and
    dipping toward the plane over frames 1..``frames``: temporal tests
    (shimmering, level changes from frame to frame)."""
    scene = checkerboard(size=size, texture=texture)
    cam = scene.camera
    scene.frame_start, scene.frame_end = 1, frames
    for f, (y, yaw, pitch) in ((1, (0.0, 0.0, 20.0)), (frames, (3.0, 25.0, 8.0))):
        cam.location = (0.0, y, CHECKER_VIEW["camera_height"])
        cam.rotation_euler = (math.radians(90 - pitch), 0, math.radians(yaw))
        cam.keyframe_insert("location", frame=f)
        cam.keyframe_insert("rotation_euler", frame=f)
    scene.frame_set(1)
    return scene


# ---- Hard cases -------------------------------------------------------------------------------


def grazing(*, size: int = 600, texture: int = 1024, angle_deg: float = 89.0):
    """The checkerboard plane seen with the view axis ``angle_deg`` from the
    plane's normal (89: one degree above the plane): extreme anisotropy."""
    scene = checkerboard(size=size, texture=texture)
    scene.camera.rotation_euler = (math.radians(angle_deg), 0, 0)
    scene.camera.location.z = 0.05
    return scene


def seam(*, size: int = 200, texture: int = 256):
    """Two faces side by side whose UVs jump at the shared edge (u 0..0.5 on
    the left face, 0.7..1.2 on the right): the pixels on the edge belong to
    one face or the other, each with its own plane's footprint."""
    scene = reset()
    set_render(scene, size, size)
    img = image_from_array("checkerboard", synthetic.checkerboard(texture, 8))
    verts = [(-1, -1, 0), (0, -1, 0), (1, -1, 0), (-1, 1, 0), (0, 1, 0), (1, 1, 0)]
    faces = [(0, 1, 4, 3), (1, 2, 5, 4)]
    uvs = [(0.0, 0.0), (0.5, 0.0), (0.5, 1.0), (0.0, 1.0), (0.7, 0.0), (1.2, 0.0), (1.2, 1.0), (0.7, 1.0)]
    mesh_object("seam", verts, faces, uvs, scene=scene, material=textured_material("checkerboard", img))
    add_camera(location=(0.0, -1.8, 1.6), rotation=(math.radians(45), 0, 0), angle_deg=50.0, scene=scene)
    return scene


def tiny_texture(*, size: int = 200, texture: int = 4, tiles: float = 400.0):
    """A ``texture`` x ``texture`` checkerboard repeated ``tiles`` times across
    a plane seen from above: each pixel's footprint covers many copies of the
    whole texture (the top MIP level and beyond)."""
    scene = reset()
    set_render(scene, size, size)
    img = image_from_array("tiny", synthetic.checkerboard(texture, 2))
    grid_plane("plane", 2.0, 2.0, uv_scale=(tiles, tiles), material=textured_material("tiny", img))
    add_camera(location=(0.0, -1.0, 1.2), rotation=(math.radians(40), 0, 0), angle_deg=60.0, scene=scene)
    return scene


BUILDERS = {
    "checkerboard": checkerboard,
    "map": map_plane,
    "tunnel": tunnel,
    "sphere": sphere,
    "camera_animation": camera_animation,
    "grazing_89": grazing,
    "seam": seam,
    "tiny_texture": tiny_texture,
}

# The image each scene's materials sample (what `ffmip bake --image` takes).
IMAGES = {"checkerboard": "checkerboard", "map": "map", "tunnel": "checkerboard", "sphere": "sphere",
          "camera_animation": "checkerboard", "grazing_89": "checkerboard", "seam": "checkerboard",
          "tiny_texture": "tiny"}
