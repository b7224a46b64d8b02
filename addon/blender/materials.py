"""Apply a bake to materials, and take it out again.

In each target material, beside every top-level Image Texture node that
samples the scene's texture ("the original"), :func:`apply` inserts:

- the "FFMIP Footprint Texture" group (``footprint_node.py``), whose
  ``Lookup`` input picks screen or camera lookup;
- per baked mode, an Image Texture holding ``OUT/<mode>/frame_NNNN.exr``
  (Closest, Extend, Non-Color, channel-packed alpha so colours pass
  unchanged; an image sequence when several frames were baked);
- a switch: a Value node "FFMIP Show" (0 = the original, k = the k-th mode)
  and per mode a weight w_k = (Show == k) times the bake's alpha, so pixels
  the bake did not see (alpha = mask = 0) keep the original; the result is
  original * (1 - sum w) + sum(bake_k * w_k), in Vector Math nodes: with
  weights 0 and 1 that is exactly one input plus zeros, where a Mix node's
  a + t (b - a) (Blender 4.x) rounds the bake by up to an ulp;

and wires the result to every socket the original's Color went to. The
original nodes, their settings and every other link stay as they were;
:func:`remove` deletes our nodes and re-links the original's Color, which
restores the material exactly. Everything inserted carries
``node["ffmip_owned"] = 1`` and an ``FFMIP `` name; a re-apply replaces only ours.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import bpy

from .. import bake as writer
from . import footprint_node, images
from . import scene_footprints as fpm

OWNED = footprint_node.OWNED
ORIGINAL = "original"
_FRAME = re.compile(r"frame_(\d+)\.exr$")


@dataclass
class Applied:
    """What :func:`apply` did: materials changed (names), the bake images
    (mode -> image name), the group's name, the baked frames,
    (material, reason) for each target left alone, and notes for the user."""

    materials: list = field(default_factory=list)
    images: dict = field(default_factory=dict)
    group: str = ""
    frames: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    notes: list = field(default_factory=list)


def baked_frames(out, modes=None) -> dict[str, list[int]]:
    """mode -> sorted frame numbers of ``out/<mode>/frame_NNNN.exr``, for
    ``modes`` (list or comma-separated; default every mode found). Raises
    BakeError when the folder or a mode's frames are missing."""
    out = Path(bpy.path.abspath(str(out)))
    if not out.is_dir():
        raise writer.BakeError(f"no bake folder {str(out)!r}; bake first")
    found = {}
    for sub in sorted(p for p in out.iterdir() if p.is_dir()):
        frames = sorted(int(m.group(1)) for p in sub.iterdir() if (m := _FRAME.match(p.name)))
        if frames:
            found[sub.name] = frames
    wanted = list(found) if modes is None else writer.check_modes(modes)
    missing = [m for m in wanted if m not in found]
    if missing or not wanted:
        raise writer.BakeError(f"{str(out)!r} has no frame_NNNN.exr for {missing or 'any mode'} (baked: {sorted(found) or 'none'})")
    return {m: found[m] for m in wanted}


def _bake_image(out: Path, mode: str, frames: list[int]):
    """Our image "FFMIP <mode>" showing the mode's first frame file; a
    sequence when there are several frames. An owned image of that mode is
    reused (so materials keep pointing at it); a user's image never is."""
    path = out / mode / f"{writer.frame_name(frames[0])}.exr"
    filepath = bpy.path.relpath(str(path)) if bpy.data.filepath else str(path)
    img = next((i for i in bpy.data.images if i.get(OWNED) and i.get("ffmip_mode") == mode), None)
    if img is None:
        img = bpy.data.images.load(str(path), check_existing=False)
        img.name = f"FFMIP {mode}"
        img[OWNED] = 1
        img["ffmip_mode"] = mode
    img.filepath = filepath
    img.source = "SEQUENCE" if len(frames) > 1 else "FILE"
    img.colorspace_settings.name = "Non-Color"
    img.alpha_mode = "CHANNEL_PACKED"
    img.reload()
    return img


def target_materials(scene, image) -> list:
    """Materials of the scene's rendered meshes that sample ``image`` in an
    Image Texture node (top level or inside a group), each once, in object order."""
    mats = []
    for ob in scene.objects:
        if ob.type != "MESH" or ob.hide_render:
            continue
        for slot in ob.material_slots:
            m = slot.material
            if m is not None and m not in mats and m.node_tree is not None and fpm._node_trees_use(m.node_tree, image, set()):
                mats.append(m)
    return mats


def _originals(tree, image) -> list:
    return [n for n in tree.nodes if n.type == "TEX_IMAGE" and n.image == image and not n.get(OWNED)]


def apply(scene, *, out, image, camera=None, materials=None, modes=None, lookup: str = "SCREEN",
          show: str | None = None) -> Applied:
    """Inserts the bake in ``out`` into the materials (see the module docstring).

    Args:
        scene: the baked scene (its camera and render settings give the
            camera lookup's constants).
        out: the bake folder (``OUT/<mode>/frame_NNNN.exr``; Blender's ``//``
            relative paths work).
        image: the scene's texture (``bpy.types.Image`` or name), whose
            Image Texture nodes are the originals.
        camera: the bake camera (object or name); default ``scene.camera``.
        materials: materials or names; default :func:`target_materials`.
        modes: the baked modes to insert; default all found in ``out``.
        lookup: "SCREEN" or "CAMERA", set on each group node's Lookup input.
        show: what renders: "original" or a mode; default the first mode.

    Raises:
        BakeError: missing bake, unknown mode or ``show``, a material that is
            not a node material.
        FootprintError: a camera that cannot be mapped.
    """
    if lookup not in footprint_node.LOOKUPS:
        raise writer.BakeError(f"lookup must be one of {sorted(footprint_node.LOOKUPS)}, got {lookup!r}")
    img = images.find_image(image)
    frames = baked_frames(out, modes)
    choices = [ORIGINAL, *frames]
    show = show or next(iter(frames))
    if show not in choices:
        raise writer.BakeError(f"show must be one of {choices}, got {show!r}")
    group = footprint_node.ensure_group(scene, camera)
    out_path = Path(bpy.path.abspath(str(out)))
    baked = {m: _bake_image(out_path, m, f) for m, f in frames.items()}
    result = Applied(images={m: i.name for m, i in baked.items()}, group=group.name,
                     frames=sorted({f for fs in frames.values() for f in fs}))
    for mode, fs in frames.items():
        if len(fs) > 1 and fs[-1] - fs[0] + 1 != len(fs):
            missing = sorted(set(range(fs[0], fs[-1] + 1)) - set(fs))
            result.notes.append(f"{mode}: no bake for frames {_ranges(missing)} between {fs[0]} and {fs[-1]}; "
                                f"the sequence has no image there (bake every frame for an animation)")
    for mat in _materials(scene, img, materials):
        remove_from(mat)
        origins = _originals(mat.node_tree, img)
        if not origins:
            inside = fpm._node_trees_use(mat.node_tree, img, set())
            result.skipped.append((mat.name, f"uses {img.name!r} only inside a node group, which other materials may share"
                                   if inside else f"does not use {img.name!r}"))
            continue
        wired = 0
        for orig in origins:
            if orig.outputs["Color"].links:
                _insert(mat.node_tree, orig, group, baked, frames, footprint_node.LOOKUPS[lookup], choices.index(show))
                wired += 1
        if wired:
            result.materials.append(mat.name)
        else:
            result.skipped.append((mat.name, f"nothing uses the Color of its {img.name!r} Image Texture"))
    return result


def _ranges(frames: list[int]) -> str:
    """[2, 3, 4, 7] -> "2-4, 7"."""
    runs, start = [], frames[0]
    for a, b in zip(frames, frames[1:] + [None]):
        if b != a + 1:
            runs.append(str(a) if a == start else f"{start}-{a}")
            start = b
    return ", ".join(runs)


def _materials(scene, image, materials) -> list:
    if materials is None:
        return target_materials(scene, image)
    mats = []
    for m in materials:
        mat = bpy.data.materials.get(m) if isinstance(m, str) else m
        if not isinstance(mat, bpy.types.Material):
            raise writer.BakeError(f"materials: no material {m!r}")
        if mat.node_tree is None:
            raise writer.BakeError(f"material {mat.name!r} does not use nodes")
        mats.append(mat)
    return mats


def _insert(tree, orig, group, baked: dict, frames: dict, lookup: float, show: int):
    """Our nodes beside ``orig``, in place of the links from its Color."""
    nodes, links = tree.nodes, tree.links
    x0, y0 = orig.location.x, orig.location.y - 320
    tag = orig.name

    def node(kind, name, x, y):
        n = nodes.new(kind)
        n.name = n.label = f"FFMIP {tag} {name}"
        n.location = (x, y)
        n.select = False
        n[OWNED] = 1
        n["ffmip_source"] = tag
        return n

    def wire(n, operation, args):
        n.operation = operation
        for slot, arg in zip((i for i in n.inputs if i.enabled), args):
            if isinstance(arg, float):
                slot.default_value = arg
            else:
                links.new(arg, slot)
        return n

    def math_node(name, operation, args, x, y):
        return wire(node("ShaderNodeMath", name, x, y), operation, args)

    def vector_node(name, operation, args, x, y):
        return wire(node("ShaderNodeVectorMath", name, x, y), operation, args)

    lookup_node = node("ShaderNodeGroup", "Footprint Texture", x0 - 300, y0)
    lookup_node.node_tree = group
    lookup_node.inputs["Lookup"].default_value = lookup
    selector = node("ShaderNodeValue", "Show", x0 - 300, y0 - 160)
    selector.outputs[0].default_value = show
    selector.label = f"FFMIP Show (0 = original, {', '.join(f'{k} = {m}' for k, m in enumerate(baked, 1))})"
    total = weights = None  # sum of bake_k * w_k, sum of w_k
    for k, (mode, img) in enumerate(baked.items(), 1):
        y = y0 - 300 * k
        tex = node("ShaderNodeTexImage", mode, x0, y)
        tex.image, tex.interpolation, tex.extension = img, "Closest", "EXTEND"
        if img.source == "SEQUENCE":
            first, last = frames[mode][0], frames[mode][-1]
            user = tex.image_user
            user.frame_start, user.frame_duration, user.frame_offset = first, last - first + 1, first - 1
            user.use_auto_refresh = True
        links.new(lookup_node.outputs["Vector"], tex.inputs["Vector"])
        chosen = math_node(f"{mode} chosen", "COMPARE", (selector.outputs[0], float(k), 0.5), x0 + 300, y - 120)
        weight = math_node(f"{mode} weight", "MULTIPLY", (chosen.outputs[0], tex.outputs["Alpha"]), x0 + 450, y - 120)
        part = vector_node(f"{mode} part", "SCALE", (tex.outputs["Color"], weight.outputs[0]), x0 + 600, y)
        if total is None:
            total, weights = part.outputs[0], weight.outputs[0]
        else:
            total = vector_node(f"{mode} sum", "ADD", (total, part.outputs[0]), x0 + 750, y).outputs[0]
            weights = math_node(f"{mode} weights", "ADD", (weights, weight.outputs[0]), x0 + 750, y - 120).outputs[0]
    keep = math_node("keep", "SUBTRACT", (1.0, weights), x0 + 900, y0 - 120)
    kept = vector_node("kept", "SCALE", (orig.outputs["Color"], keep.outputs[0]), x0 + 1050, y0)
    result = vector_node("result", "ADD", (kept.outputs[0], total), x0 + 1200, y0)
    result["ffmip_role"] = "output"
    for link in list(orig.outputs["Color"].links):
        if link.to_node.get(OWNED):
            continue
        to_socket, muted = link.to_socket, link.is_muted
        links.remove(link)
        links.new(result.outputs[0], to_socket).is_muted = muted


def remove_from(material) -> int:
    """Takes our nodes out of ``material`` and re-links each original's
    Color where ours went; returns how many nodes were removed."""
    tree = material.node_tree
    if tree is None:
        return 0
    ours = [n for n in tree.nodes if n.get(OWNED)]
    for out in ours:
        if out.get("ffmip_role") != "output":
            continue
        orig = tree.nodes.get(out["ffmip_source"])
        targets = [(l.to_socket, l.is_muted) for o in out.outputs for l in o.links if not l.to_node.get(OWNED)]
        if orig is None:  # the user deleted the original: leave its destinations unlinked
            continue
        for to_socket, muted in targets:
            tree.links.new(orig.outputs["Color"], to_socket).is_muted = muted
    for n in ours:
        tree.nodes.remove(n)
    return len(ours)


def remove(materials=None) -> list[str]:
    """Takes our nodes out of ``materials`` (materials or names; default
    every material) and returns the names of those that had any. Our
    images and group stay in the file (they have no users left and are not
    saved unless someone uses them)."""
    mats = bpy.data.materials if materials is None else _materials(None, None, materials)
    return [m.name for m in mats if remove_from(m)]


# ---- Cycles' pixel filter ------------------------------------------------------------

EXACT_FILTER_WIDTH = 0.01  # px: every sample lands within 0.005 px of the pixel centre
_PREVIOUS_FILTER = "ffmip_previous_filter_width"


def _is_exact(width: float) -> bool:
    # The property is float32: 0.01 reads back as 0.0099999998.
    return width <= EXACT_FILTER_WIDTH * (1 + 1e-6)


def filter_note(scene) -> str | None:
    """None when Cycles' pixel filter lets each render pixel show its bake
    texel exactly; else what the current filter does to the bake."""
    width = scene.cycles.filter_width
    if _is_exact(width):
        return None
    return (f"Cycles' pixel filter is {width:g} px wide: each render pixel averages samples up to "
            f"{width / 2:g} px from its centre, so it blends neighbouring bake texels (a second filter on the "
            f"filtered bake) and the render is not the bake; {EXACT_FILTER_WIDTH:g} px shows it exactly")


def set_exact_filter(scene) -> str:
    """Sets ``scene.cycles.filter_width`` to :data:`EXACT_FILTER_WIDTH`,
    keeping the first value it replaces in the scene for
    :func:`restore_filter`; returns what changed, for the user."""
    width = scene.cycles.filter_width
    if _is_exact(width):
        return f"Cycles pixel filter width is already {EXACT_FILTER_WIDTH:g} px"
    if _PREVIOUS_FILTER not in scene:
        scene[_PREVIOUS_FILTER] = width
    scene.cycles.filter_width = EXACT_FILTER_WIDTH
    return f"Cycles pixel filter width {width:g} -> {EXACT_FILTER_WIDTH:g} px, so each pixel shows its bake texel exactly (Remove restores it)"


def restore_filter(scene) -> str | None:
    """Puts back the filter width :func:`set_exact_filter` replaced, if it
    did and the user has not changed it since; returns what changed."""
    if _PREVIOUS_FILTER not in scene:
        return None
    width = scene.pop(_PREVIOUS_FILTER)
    if not _is_exact(scene.cycles.filter_width):
        return None  # changed by hand since: the user's choice wins
    scene.cycles.filter_width = width
    return f"Cycles pixel filter width restored to {width:g} px"
