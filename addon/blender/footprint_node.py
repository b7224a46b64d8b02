"""The "FFMIP Footprint Texture" shader node group: the lookup vector that
shows a camera-view bake in an ordinary Cycles or EEVEE render.

It is built from core shader nodes only (no OSL, no Python), so a .blend
that uses it renders where ffmip is not installed. Shader groups have no
image sockets, so the group outputs the vector and the Image Texture node
that holds the bake sits beside it (``materials.py`` wires both); that
node must use Closest interpolation and Extend, and the image Non-Color,
so each render pixel reads one bake texel unchanged.

Inputs: ``Lookup`` (0 = screen, 1 = camera). Output: ``Vector``.

- Screen: Texture Coordinate's Window output, the render's own (u, v) over
  the frame. Exact when the render uses the bake's camera, resolution and
  percentage, since then render pixel (i, j) is bake pixel (i, j).
- Camera: Texture Coordinate's Object output with the bake camera as object
  (camera space), divided by the depth and mapped by the constants of
  :func:`ffmip.camera_mapping.reprojection` (shift, sensor fit, pixel
  aspect, resolution percentage, orthographic or perspective), so each
  shaded point reads the texel where the bake camera saw it: right also in
  reflections and from other cameras.

The constants are the camera's and the scene's render settings when
:func:`ensure_group` ran; a later change to the lens, shift, sensor or
resolution needs a re-apply (the camera's motion is followed, since the
Texture Coordinate node reads the camera's transform at render time).
"""

from __future__ import annotations

import bpy
import numpy as np

from .. import camera_mapping
from . import scene_footprints as fpm

GROUP_NAME = "FFMIP Footprint Texture"
OWNED = "ffmip_owned"
LOOKUPS = {"SCREEN": 0.0, "CAMERA": 1.0}
# Group-internal node names the constants live in (read back by tests and re-applies).
DEPTH_NODE = "FFMIP Depth"
PIXEL_NODE = "FFMIP Pixel"
CAMERA_NODE = "FFMIP Camera Space"


def socket(sockets, identifier: str):
    """The socket with ``identifier`` (``sockets[name]`` matches names, which
    the Mix node repeats for each data type)."""
    found = next((s for s in sockets if s.identifier == identifier), None)
    if found is None:
        raise KeyError(f"no socket {identifier!r} (have {[s.identifier for s in sockets]})")
    return found


def camera_reprojection(scene, camera=None) -> camera_mapping.Reprojection:
    """The :class:`~ffmip.camera_mapping.Reprojection` of ``camera``
    (object or name; default the scene's) for the scene's render size after
    percentage and pixel aspect, as evaluated at the current frame. Raises
    :class:`~ffmip.blender.FootprintError` for what cannot be mapped."""
    cam_obj = fpm._camera_object(scene, camera)
    cam = cam_obj.evaluated_get(fpm._depsgraph(scene)).data
    width, height = fpm.render_size(scene)
    scale = np.linalg.norm(np.array(cam_obj.matrix_world, float)[:3, :3], axis=0)
    try:
        return camera_mapping.reprojection(cam, width, height, scene.render.pixel_aspect_x,
                                           scene.render.pixel_aspect_y, object_scale=scale)
    except ValueError as e:
        raise fpm.FootprintError(f"camera {cam_obj.name!r}: {e}") from None


def find_group():
    """Our Footprint Texture group, or None. Only a group tagged as ours
    counts: a user's group that happens to carry the name is left alone."""
    return next((g for g in bpy.data.node_groups if g.get(OWNED) and g.get("ffmip_kind") == "footprint_texture"), None)


def ensure_group(scene, camera=None):
    """Our "FFMIP Footprint Texture" group with ``camera``'s constants (see
    the module docstring); created on first use, rebuilt in place after
    (the group ID stays, so every material that uses it follows). Its
    custom properties ``ffmip_camera`` and ``ffmip_size`` show a person
    which camera and render size the constants are for."""
    cam_obj = fpm._camera_object(scene, camera)
    mapping = camera_reprojection(scene, cam_obj)
    group = find_group()
    if group is None:
        group = bpy.data.node_groups.new(GROUP_NAME, "ShaderNodeTree")
        group[OWNED] = 1
        group["ffmip_kind"] = "footprint_texture"
    group.nodes.clear()
    group.interface.clear()
    _build(group, cam_obj, mapping)
    group["ffmip_camera"] = cam_obj.name
    group["ffmip_size"] = list(fpm.render_size(scene))
    return group


def _build(group, cam_obj, mapping):
    """Screen and camera lookups and the switch between them (see the module docstring)."""
    lookup = group.interface.new_socket("Lookup", in_out="INPUT", socket_type="NodeSocketFloat")
    lookup.default_value, lookup.min_value, lookup.max_value = 0.0, 0.0, 1.0
    lookup.description = "0: screen (Window) coordinates, exact for the bake camera; 1: re-projection through the bake camera"
    vector = group.interface.new_socket("Vector", in_out="OUTPUT", socket_type="NodeSocketVector")
    vector.description = "(u, v, 0) for an Image Texture holding the bake (Closest, Extend, Non-Color)"
    nodes, links = group.nodes, group.links

    def node(kind, name, x, y):
        n = nodes.new(kind)
        n.name = n.label = name
        n.location = (x, y)
        return n

    inputs = node("NodeGroupInput", "Group Input", -900, 0)
    outputs = node("NodeGroupOutput", "Group Output", 400, 0)
    window = node("ShaderNodeTexCoord", "FFMIP Window", -700, 300)

    # Camera: (x, y, z) in the camera object's space; w = -z (perspective)
    # or 1 (orthographic) as z * -p + (1 - p), p = 1 or 0, so w is exact.
    space = node("ShaderNodeTexCoord", CAMERA_NODE, -900, -200)
    space.object = cam_obj
    split = node("ShaderNodeSeparateXYZ", "FFMIP Split", -700, -300)
    depth = node("ShaderNodeMath", DEPTH_NODE, -500, -300)
    depth.operation = "MULTIPLY_ADD"
    p = 1.0 if mapping.perspective else 0.0
    depth.inputs[1].default_value, depth.inputs[2].default_value = -p, 1.0 - p
    depth_xyz = node("ShaderNodeCombineXYZ", "FFMIP Depth XYZ", -300, -300)
    divide = node("ShaderNodeVectorMath", "FFMIP Divide", -100, -200)
    divide.operation = "DIVIDE"
    pixel = node("ShaderNodeVectorMath", PIXEL_NODE, 100, -200)
    pixel.operation = "MULTIPLY_ADD"
    pixel.inputs[1].default_value = (mapping.scale[0], mapping.scale[1], 0.0)
    pixel.inputs[2].default_value = (mapping.offset[0], mapping.offset[1], 0.0)

    switch = node("ShaderNodeMix", "FFMIP Lookup", 250, 0)
    switch.data_type = "VECTOR"
    links.new(space.outputs["Object"], split.inputs[0])
    links.new(split.outputs["Z"], depth.inputs[0])
    for axis in "XYZ":
        links.new(depth.outputs[0], depth_xyz.inputs[axis])
    links.new(space.outputs["Object"], divide.inputs[0])
    links.new(depth_xyz.outputs[0], divide.inputs[1])
    links.new(divide.outputs[0], pixel.inputs[0])
    links.new(inputs.outputs["Lookup"], socket(switch.inputs, "Factor_Float"))
    links.new(window.outputs["Window"], socket(switch.inputs, "A_Vector"))
    links.new(pixel.outputs[0], socket(switch.inputs, "B_Vector"))
    links.new(socket(switch.outputs, "Result_Vector"), outputs.inputs["Vector"])


def group_reprojection(group) -> camera_mapping.Reprojection:
    """The constants ``group`` holds, read back from its nodes."""
    pixel, depth = group.nodes[PIXEL_NODE], group.nodes[DEPTH_NODE]
    scale, offset = pixel.inputs[1].default_value, pixel.inputs[2].default_value
    return camera_mapping.Reprojection(scale=(scale[0], scale[1]), offset=(offset[0], offset[1]),
                                       perspective=depth.inputs[1].default_value != 0.0)
