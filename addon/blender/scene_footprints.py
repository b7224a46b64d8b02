"""Per-pixel UV footprints of a Blender camera view.

One pixel from the camera to its footprint:

1. :func:`camera_rays` turns the camera (perspective or orthographic, sensor
   fit, shift, pixel aspect, resolution percentage, clip range) into rays
   affine in pixel coordinates, in double precision, by Blender's own view-
   plane rule (``BKE_camera_params_compute_viewplane``).
2. :func:`footprints` reads the evaluated depsgraph's mesh instances
   (modifiers, geometry nodes, instancing, the current frame) with
   ``foreach_get``, moves their triangles into camera space, and hands them
   to the native rasteriser (``addon/native/raster.h``), which finds the
   nearest triangle at each pixel centre and the four pixel-corner UVs on
   that triangle's plane.

Only the target objects are rasterised: other objects neither show nor
occlude. The evaluated depsgraph is the one Python can reach (viewport
evaluation): a modifier whose viewport and render settings differ (a
Subdivision Surface's ``levels`` and ``render_levels``) gives the viewport's
geometry. Objects hidden for render are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from .. import _native
from ..errors import FootprintError, OptionTypeError, OptionValueError


@dataclass
class Footprints:
    """What :func:`footprints` returns. Pixel (row j, column i), row 0 at the
    bottom of the image (Blender's order).

    Attributes:
        quads: float64 (H, W, 4, 2) UV corners of each pixel's footprint,
            corners (i, j), (i+1, j), (i+1, j+1), (i, j+1) in pixel
            coordinates; 0 where ``mask`` is False.
        mask: bool (H, W), the pixel's centre sees a target object.
        object_index: int32 (H, W), index into ``objects`` of what the centre
            sees, -1 where ``mask`` is False.
        objects: names of the target objects (instances count as the object
            they instance).
        triangle: int32 (H, W), index of the hit triangle in the order the
            triangles were gathered, -1 where unmasked (for debugging).
        uv: float64 (H, W, 2), UV at the pixel centre; 0 where unmasked.
        clipped: bool (H, W), a corner ray met the plane only outside the clip
            range, so the footprint was cut at the clip boundary.
        triangles: how many triangles were rasterised.
        camera: the camera object's name; frame: the scene frame.
    """

    quads: np.ndarray
    mask: np.ndarray
    object_index: np.ndarray
    objects: tuple
    triangle: np.ndarray
    uv: np.ndarray
    clipped: np.ndarray
    triangles: int
    camera: str
    frame: int

    @property
    def shape(self) -> tuple[int, int]:
        return self.mask.shape


# ---- Camera ------------------------------------------------------------------------


def render_size(scene) -> tuple[int, int]:
    """(width, height) in pixels after the resolution percentage, as Blender
    computes it (integer division)."""
    r = scene.render
    return r.resolution_x * r.resolution_percentage // 100, r.resolution_y * r.resolution_percentage // 100


def _camera_object(scene, camera):
    if camera is None:
        camera = scene.camera
        if camera is None:
            raise FootprintError(f"scene {scene.name!r} has no active camera; set scene.camera or pass camera=")
    elif isinstance(camera, str):
        name = camera
        camera = bpy.data.objects.get(name)
        if camera is None:
            raise FootprintError(f"no object named {name!r} for camera=")
    if not isinstance(camera, bpy.types.Object) or camera.type != "CAMERA":
        raise FootprintError(f"camera must be a camera object, got {camera!r}")
    if camera.data.type not in ("PERSP", "ORTHO"):
        raise FootprintError(
            f"camera {camera.name!r} is {camera.data.type}; only perspective and orthographic cameras are supported"
        )
    return camera


def _viewplane(cam, width: int, height: int, aspect_x: float, aspect_y: float):
    """(xmin, xmax, ymin, ymax) of the view plane at distance clip_start
    (perspective) or in camera units (orthographic); Blender's
    BKE_camera_params_compute_viewplane with zoom 1 and no render border."""
    ycor = aspect_y / aspect_x
    if cam.type == "ORTHO":
        pixsize = cam.ortho_scale
    else:
        sensor = cam.sensor_height if cam.sensor_fit == "VERTICAL" else cam.sensor_width
        pixsize = sensor * cam.clip_start / cam.lens
    fit = cam.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if aspect_x * width >= aspect_y * height else "VERTICAL"
    viewfac = width if fit == "HORIZONTAL" else ycor * height
    pixsize /= viewfac
    dx, dy = cam.shift_x * viewfac, cam.shift_y * viewfac
    return (
        (-0.5 * width + dx) * pixsize,
        (0.5 * width + dx) * pixsize,
        (-0.5 * ycor * height + dy) * pixsize,
        (0.5 * ycor * height + dy) * pixsize,
    )


@dataclass
class CameraRays:
    """The camera as the rasteriser takes it; see ``addon/native/raster.h``.

    rays: (6, 3) origin, origin_dx, origin_dy, dir, dir_dx, dir_dy, camera
    space; projection: (4, 4) camera space to clip space; world_to_camera:
    (4, 4); width, height; clip_start, clip_end."""

    rays: np.ndarray
    projection: np.ndarray
    world_to_camera: np.ndarray
    width: int
    height: int
    clip_start: float
    clip_end: float
    ortho: bool

    def ray(self, x, y):
        """Origin and direction (camera space) of pixel point(s) (x, y)."""
        x, y = np.asarray(x, float)[..., None], np.asarray(y, float)[..., None]
        r = self.rays
        return r[0] + x * r[1] + y * r[2], r[3] + x * r[4] + y * r[5]


def camera_rays(scene, camera=None, depsgraph=None) -> CameraRays:
    """The rays of ``camera`` (default: the scene's) for the scene's render
    size, pixel aspect and the camera's lens, sensor fit, shift and clip
    range, as evaluated at the current frame. Raises :class:`FootprintError`
    for what is not supported."""
    cam_obj = _camera_object(scene, camera)
    cam_obj = cam_obj.evaluated_get(depsgraph or _depsgraph(scene))
    cam = cam_obj.data
    width, height = render_size(scene)
    if width < 1 or height < 1:
        raise FootprintError(f"render size {width}x{height} has no pixels")
    ax, ay = scene.render.pixel_aspect_x, scene.render.pixel_aspect_y
    if not (cam.clip_start > 0 and cam.clip_end > cam.clip_start):
        raise FootprintError(f"camera {cam_obj.name!r} needs 0 < clip_start < clip_end")
    xmin, xmax, ymin, ymax = _viewplane(cam, width, height, ax, ay)
    n, f = float(cam.clip_start), float(cam.clip_end)
    sx, sy = (xmax - xmin) / width, (ymax - ymin) / height  # view-plane units per pixel
    if cam.type == "ORTHO":
        origin = np.array([[xmin, ymin, -n], [sx, 0, 0], [0, sy, 0]])
        direction = np.array([[0, 0, n - f], [0, 0, 0], [0, 0, 0]], float)
        proj = np.array(
            [
                [2 / (xmax - xmin), 0, 0, -(xmax + xmin) / (xmax - xmin)],
                [0, 2 / (ymax - ymin), 0, -(ymax + ymin) / (ymax - ymin)],
                [0, 0, -2 / (f - n), -(f + n) / (f - n)],
                [0, 0, 0, 1],
            ]
        )
    else:
        origin = np.array([[xmin, ymin, -n], [sx, 0, 0], [0, sy, 0]])
        direction = origin * (f / n - 1)  # the near-plane point scaled out to the far plane
        direction[1:, 2] = 0
        proj = np.array(
            [
                [2 * n / (xmax - xmin), 0, (xmax + xmin) / (xmax - xmin), 0],
                [0, 2 * n / (ymax - ymin), (ymax + ymin) / (ymax - ymin), 0],
                [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                [0, 0, -1, 0],
            ]
        )
    # Camera scale does not change the view (Blender normalises the matrix).
    cam_to_world = np.array(cam_obj.matrix_world, float)
    scale = np.linalg.norm(cam_to_world[:3, :3], axis=0)
    if not np.all(scale > 0):
        raise FootprintError(f"camera {cam_obj.name!r} has a zero scale")
    cam_to_world[:3, :3] /= scale
    return CameraRays(
        rays=np.vstack([origin, direction]),
        projection=proj,
        world_to_camera=np.linalg.inv(cam_to_world),
        width=width,
        height=height,
        clip_start=n,
        clip_end=f,
        ortho=cam.type == "ORTHO",
    )


# ---- Targets -----------------------------------------------------------------------


def _node_trees_use(tree, image, seen) -> bool:
    if tree is None or tree in seen:
        return False
    seen.add(tree)
    for node in tree.nodes:
        if node.type == "TEX_IMAGE" and node.image == image:
            return True
        if node.type == "GROUP" and _node_trees_use(node.node_tree, image, seen):
            return True
    return False


def uses_image(obj, image) -> bool:
    """Whether a material of ``obj`` (original object) samples ``image`` in
    an Image Texture node, also inside node groups."""
    for slot in obj.material_slots:
        mat = slot.material
        if mat is not None and mat.node_tree is not None and _node_trees_use(mat.node_tree, image, set()):
            return True
    return False


def target_object_names(scene, objects=None, image=None) -> list[str] | None:
    """Names of the objects :func:`footprints` rasterises: those of
    ``objects`` (objects or names) if given, else the meshes of ``scene``
    shown in renders whose material uses ``image`` (an Image or its name);
    None for "every visible mesh" (neither given).

    Raises:
        FootprintError: an unknown object or image, an empty ``objects``, or
            no mesh using ``image``.
    """
    if objects is not None:
        names = []
        for o in objects:
            name = o if isinstance(o, str) else getattr(o, "name", None)
            if name is None or bpy.data.objects.get(name) is None:
                raise FootprintError(f"objects: no object {o!r}")
            names.append(name)
        if not names:
            raise FootprintError("objects is empty")
        return names
    if image is not None:
        if isinstance(image, str):
            found = bpy.data.images.get(image)
            if found is None:
                raise FootprintError(f"no image named {image!r}")
            image = found
        names = [o.name for o in scene.objects if o.type == "MESH" and not o.hide_render and uses_image(o, image)]
        if not names:
            raise FootprintError(f"no mesh in scene {scene.name!r} has a material that uses image {image.name!r}")
        return names
    return None


# ---- Meshes ------------------------------------------------------------------------


def _mesh_arrays(mesh, uv_map, owner: str):
    """Triangle corner positions (n, 3, 3) float64 in object space and UVs
    (n, 3, 2) float64 of an evaluated mesh."""
    if uv_map is None:
        layer = next((l for l in mesh.uv_layers if l.active_render), None) or mesh.uv_layers.active
        if layer is None:
            raise FootprintError(f"object {owner!r} has no UV map; add one or leave the object out of objects=")
    else:
        layer = mesh.uv_layers.get(uv_map)
        if layer is None:
            have = ", ".join(repr(l.name) for l in mesh.uv_layers) or "none"
            raise FootprintError(f"object {owner!r} has no UV map {uv_map!r} (it has: {have})")
    mesh.calc_loop_triangles()
    nt = len(mesh.loop_triangles)
    loops = np.empty(nt * 3, np.int32)
    verts = np.empty(nt * 3, np.int32)
    mesh.loop_triangles.foreach_get("loops", loops)
    mesh.loop_triangles.foreach_get("vertices", verts)
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    uv = np.empty(len(mesh.loops) * 2, np.float32)
    layer.data.foreach_get("uv", uv)
    return co.reshape(-1, 3).astype(np.float64)[verts].reshape(nt, 3, 3), uv.reshape(-1, 2).astype(np.float64)[loops].reshape(nt, 3, 2)


def _depsgraph(scene):
    if bpy.context.scene == scene:
        return bpy.context.evaluated_depsgraph_get()
    # Another scene: evaluate it as if it were the context's.
    layer = next((l for l in scene.view_layers if l.use), scene.view_layers[0])
    with bpy.context.temp_override(scene=scene, view_layer=layer):
        return bpy.context.evaluated_depsgraph_get()


def footprints(scene, *, camera=None, objects=None, uv_map=None, image=None, threads: int = 0) -> Footprints:
    """The camera view's per-pixel UV footprints.

    Args:
        scene: a ``bpy.types.Scene``; its render size (after percentage) and
            current frame are used.
        camera: camera object or name; default ``scene.camera``.
        objects: target objects (objects or names). Default: the meshes whose
            material uses ``image`` if given, else every visible mesh.
            Instances of a target (collection instances, geometry nodes,
            particles) count as that target.
        uv_map: UV map name; default each mesh's active render UV map.
        image: a ``bpy.types.Image`` or name, to pick the default targets.
        threads: rasteriser threads, 0 = all cores.

    Raises:
        FootprintError: no camera, a panoramic camera, a target without the
            UV map, unknown objects, or no object using ``image``.
    """
    if isinstance(threads, bool) or not isinstance(threads, int):
        raise OptionTypeError(f"threads must be an int >= 0 (0 = all cores), got {type(threads).__name__}")
    if threads < 0:
        raise OptionValueError(f"threads must be an int >= 0 (0 = all cores), got {threads!r}")
    names = target_object_names(scene, objects, image)
    index_of = {n: k for k, n in enumerate(names)} if names is not None else {}
    order = list(names) if names is not None else []
    dg = _depsgraph(scene)
    rays = camera_rays(scene, camera, dg)

    positions, uvs, owners = [], [], []
    cache = {}
    for inst in dg.object_instances:
        ob = inst.object
        if ob.type != "MESH":
            continue
        name = ob.original.name
        parent = inst.parent.original if inst.is_instance and inst.parent is not None else None
        if names is not None:
            if name not in index_of and parent is not None and parent.name in index_of:
                name = parent.name  # geometry made by a target's own instancing
            if name not in index_of:
                continue
        else:
            # An instance shows when its instancer does (its source is often hidden).
            if (parent if parent is not None else ob.original).hide_render:
                continue
            if name not in index_of:
                index_of[name] = len(order)
                order.append(name)
        mesh = ob.data
        if mesh is None or len(mesh.polygons) == 0:
            continue  # e.g. a geometry-nodes object whose output is only instances
        key = (mesh.as_pointer(), uv_map)
        if key not in cache:
            cache[key] = _mesh_arrays(mesh, uv_map, name)
        p, uv = cache[key]
        if not len(p):
            continue
        m = rays.world_to_camera @ np.array(inst.matrix_world, float)
        positions.append(p @ m[:3, :3].T + m[:3, 3])
        uvs.append(uv)
        owners.append(np.full(len(p), index_of[name], np.int32))

    if positions:
        P, U, O = np.concatenate(positions), np.concatenate(uvs), np.concatenate(owners)
    else:
        P, U, O = np.zeros((0, 3, 3)), np.zeros((0, 3, 2)), np.zeros(0, np.int32)
    quads, mask, obj, tri, clipped, uv = _native.rasterize(
        rays.width, rays.height, rays.rays, rays.projection, rays.clip_start, rays.clip_end,
        np.ascontiguousarray(P), np.ascontiguousarray(U), np.ascontiguousarray(O), threads,
    )
    return Footprints(
        quads=quads,
        mask=mask.astype(bool),
        object_index=obj,
        objects=tuple(order),
        triangle=tri,
        uv=uv,
        clipped=clipped.astype(bool),
        triangles=len(P),
        camera=_camera_object(scene, camera).name,
        frame=scene.frame_current,
    )
