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


def uv_material(name: str = "show_uv"):
    """A material whose emission colour is the UV coordinate (u, v, 0):
    renders Cycles' own UV at each pixel."""
    mat = _new_material(name)
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    coords = nt.nodes.new("ShaderNodeTexCoord")
    em = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(coords.outputs["UV"], em.inputs["Color"])
    nt.links.new(em.outputs[0], out.inputs["Surface"])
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
    faces, uvs = [], []
    for j in range(ny):
        for i in range(nx):
            k = j * (nx + 1) + i
            f = (k, k + 1, k + nx + 2, k + nx + 1)
            faces.append(f)
            for v in f:
                x, y, _ = verts[v]
                uvs.append((uv_offset[0] + uv_scale[0] * (x / size_x + 0.5), uv_offset[1] + uv_scale[1] * (y / size_y + 0.5)))
    return mesh_object(name, verts, faces, uvs, scene=scene, material=material)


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
