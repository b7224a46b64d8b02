"""Compositor trees that compare bakes: the modes side by side, each one's
difference to the reference as a heat map, an A/B split between two modes,
every panel written through File Output nodes.

The tree lives in a scene of its own ("FFMIP Comparison", tagged as
ffmip's), so the user's scenes and compositor trees are never touched. That
scene has no camera and no Render Layers node: rendering it runs only its
compositor. Blender 4.x keeps the tree in ``scene.node_tree`` with a
Composite node; 5.x in a compositor node group whose Group Output is the
composite, assigned to ``scene.compositing_node_group`` on 5.0-5.2 and to a
compositor effect (``scene.compositor_effects``) from 5.3, which deprecates
``compositing_node_group`` for 6.0. The
layout, palette and split follow ``ffmip.comparison``, which computes the
same panels in numpy.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import bpy

from .. import comparison
from ..bake import frame_name
from ..errors import BakeError

SCENE_NAME = "FFMIP Comparison"
#: The custom property that marks an ID (or node) as created by ffmip.
OWNED = "ffmip_owned"

_BLENDER_5 = bpy.app.version >= (5, 0, 0)
#: 5.3's stack of compositor effects, each with a node group.
_EFFECTS = hasattr(bpy.types, "SceneCompositorEffect")


@dataclass
class ComparisonResult:
    """What :func:`render_comparison` wrote.

    scene: the comparison scene; panels: panel name -> one file per frame
    (``OUT/<panel>/frame_NNNN.exr``), panel names being the modes,
    ``heat_<mode>``, ``ab_<a>_<b>`` and ``sheet``."""

    scene: object
    panels: dict = field(default_factory=dict)


# ---- Finding the bakes ------------------------------------------------------------------


def baked_modes(bake_dir) -> list[str]:
    """The modes with a baked folder (one holding ``stats.json``) under
    ``bake_dir``, sorted."""
    root = Path(bpy.path.abspath(str(bake_dir)))
    return sorted(p.parent.name for p in root.glob("*/stats.json"))


def _frame_file(bake_dir: Path, mode: str, frame: int) -> Path:
    path = bake_dir / mode / f"{frame_name(frame)}.exr"
    if not path.is_file():
        raise BakeError(f"no bake of mode {mode!r} for frame {frame}: {path} is missing; bake it first")
    return path


# ---- Nodes that differ between Blender 4.x and 5.x ----------------------------------------


def _new(tree, *idnames: str):
    """A new node of the first of ``idnames`` this Blender's compositor
    accepts (some nodes moved from Compositor* to the shared Shader* types)."""
    for idname in idnames:
        try:
            node = tree.nodes.new(idname)
        except RuntimeError:
            continue
        node[OWNED] = 1
        return node
    raise RuntimeError(f"this Blender's compositor has none of {', '.join(idnames)}")


def _image_inputs(node) -> list:
    return [s for s in node.inputs if s.type == "RGBA" and getattr(s, "enabled", True)]


def _difference(tree, a, b):
    """|a - b| per channel (alpha from ``a``)."""
    if _BLENDER_5:
        mix = _new(tree, "ShaderNodeMix")
        mix.data_type, mix.blend_type = "RGBA", "DIFFERENCE"
        mix.inputs["Factor"].default_value = 1.0
        first, second = _image_inputs(mix)
        out = next(s for s in mix.outputs if s.type == "RGBA" and s.enabled)
    else:
        mix = _new(tree, "CompositorNodeMixRGB")
        mix.blend_type = "DIFFERENCE"
        mix.inputs[0].default_value = 1.0
        first, second = mix.inputs[1], mix.inputs[2]
        out = mix.outputs[0]
    tree.links.new(a, first)
    tree.links.new(b, second)
    return out


def _math(tree, operation: str, value, operand: float, *, clamp: bool):
    node = _new(tree, "CompositorNodeMath", "ShaderNodeMath")
    node.operation, node.use_clamp = operation, clamp
    tree.links.new(value, node.inputs[0])
    node.inputs[1].default_value = operand
    return node.outputs[0]


def _heat(tree, image, reference, scale: float):
    """comparison.heat_map in nodes: difference -> luminance -> x scale,
    clamped -> per channel clamp(3 t - c)."""
    bw = _new(tree, "CompositorNodeRGBToBW")
    tree.links.new(_difference(tree, image, reference), bw.inputs[0])
    heat = _math(tree, "MULTIPLY", bw.outputs[0], scale, clamp=True)
    ramp = _math(tree, "MULTIPLY", heat, float(comparison.HEAT_CHANNELS), clamp=False)
    combine = _new(tree, "CompositorNodeCombineColor")
    combine.mode = "RGB"
    for c in range(3):
        tree.links.new(_math(tree, "SUBTRACT", ramp, float(c), clamp=True), combine.inputs[c])
    return combine.outputs[0]


def _split(tree, a, b, width: int):
    """comparison.split_ab in nodes: ``a`` on the columns left of
    ``width // 2``, ``b`` on the rest."""
    split = _new(tree, "CompositorNodeSplit")
    first, second = _image_inputs(split)
    if _BLENDER_5:  # a vertical line; the first image shows on the left
        # A quarter pixel left of the boundary, so that no column's index or
        # centre lies on the line (5.x gives a column on it to the left).
        split.inputs["Position"].default_value = ((width // 2 - 0.25) / width, 0.5)
        split.inputs["Rotation"].default_value = math.pi / 2
        left, right = first, second
    else:  # 4.x: axis and factor are properties, and the first image shows on the right
        split.axis, split.factor = "X", 50
        left, right = second, first
    tree.links.new(a, left)
    tree.links.new(b, right)
    return split.outputs[0]


def _over(tree, background, foreground):
    node = _new(tree, "CompositorNodeAlphaOver")
    bg, fg = _image_inputs(node)
    tree.links.new(background, bg)
    tree.links.new(foreground, fg)
    return node.outputs[0]


def _translate(tree, image, offset):
    node = _new(tree, "CompositorNodeTranslate")
    tree.links.new(image, node.inputs[0])
    node.inputs["X"].default_value, node.inputs["Y"].default_value = offset
    return node.outputs[0]


def _composite_input(tree):
    """The socket that is the render's result."""
    if _BLENDER_5:
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
        node = _new(tree, "NodeGroupOutput")
    else:
        node = _new(tree, "CompositorNodeComposite")
    return node.inputs[0]


def _file_output(tree, directory: Path, slots: list[str]):
    """A File Output node writing 32-bit float EXRs named ``<slot>...`` into
    ``directory``; returns its inputs in slot order."""
    node = _new(tree, "CompositorNodeOutputFile")
    if _BLENDER_5:  # 5.x: the media type first, which decides the file formats on offer
        node.format.media_type = "IMAGE"
    node.format.file_format = "OPEN_EXR"
    node.format.color_depth = "32"  # 16 would round the panels
    node.format.color_mode = "RGBA"
    if _BLENDER_5:
        node.directory, node.file_name = str(directory) + "/", ""
        node.file_output_items.clear()
        for slot in slots:
            node.file_output_items.new("RGBA", slot)
    else:
        node.base_path = str(directory) + "/"
        node.file_slots.clear()
        for slot in slots:
            node.file_slots.new(slot)
    return list(node.inputs)[: len(slots)]


# ---- The comparison scene ----------------------------------------------------------------


def _compositor_tree(scene):
    """The comparison scene's compositor tree (None where it has none)."""
    if not _BLENDER_5:
        return scene.node_tree
    if _EFFECTS:
        return next((e.node_group for e in scene.compositor_effects if e.node_group is not None), None)
    return scene.compositing_node_group


def _new_compositor_tree(scene):
    """Gives the new comparison scene an empty compositor tree and returns it."""
    if not _BLENDER_5:
        scene.use_nodes = True
        tree = scene.node_tree
        tree.nodes.clear()
        return tree
    tree = bpy.data.node_groups.new(SCENE_NAME, "CompositorNodeTree")
    tree[OWNED] = 1
    if _EFFECTS:
        scene.compositor_effects.new(SCENE_NAME).node_group = tree
    else:
        scene.compositing_node_group = tree
    return tree


def remove_comparison() -> None:
    """Removes the comparison scene and the images and node groups ffmip made
    for it; refuses to touch a scene of that name that is not ffmip's."""
    scene = bpy.data.scenes.get(SCENE_NAME)
    if scene is not None:
        if not scene.get(OWNED):
            raise BakeError(f"a scene named {SCENE_NAME!r} exists and was not made by ffmip; rename it first")
        tree = _compositor_tree(scene) if _BLENDER_5 else None
        bpy.data.scenes.remove(scene)
        if tree is not None and tree.get(OWNED) and tree.users == 0:
            bpy.data.node_groups.remove(tree)
    for image in [i for i in bpy.data.images if i.get(OWNED) and i.get("ffmip_comparison")]:
        bpy.data.images.remove(image)


def _owned_image(name: str, *, path: Path | None = None, size=None):
    if path is not None:
        image = bpy.data.images.load(str(path), check_existing=False)
    else:
        image = bpy.data.images.new(name, size[0], size[1], alpha=True, float_buffer=True)
        image.generated_color = (0.0, 0.0, 0.0, 0.0)
    image.name = name
    image.colorspace_settings.name = "Non-Color"  # the bakes' values pass through unconverted
    image[OWNED] = 1
    image["ffmip_comparison"] = 1
    return image


def build_comparison(bake_dir, modes, *, frame: int, reference: str = "reference", ab=None,
                     heat_scale: float = comparison.DEFAULT_HEAT_SCALE, output_dir=None):
    """Builds the comparison scene for the bakes in ``bake_dir`` (the layout
    ``ffmip.blender.bake`` writes), showing ``frame``.

    Args:
        bake_dir: the bake's output folder (``//`` paths are relative to the .blend).
        modes: the modes to compare, in sheet order; each needs a bake.
        reference: the mode the heat maps measure against; it needs a bake.
        ab: (mode_a, mode_b) for the split view; default the first two modes.
        heat_scale: the heat maps' gain (see ``ffmip.comparison.heat_map``).
        output_dir: where the File Output nodes write (a staging folder that
            :func:`render_comparison` sets per render).

    Returns the scene; the tree's image nodes hold ``frame``'s files."""
    bake_dir = Path(bpy.path.abspath(str(bake_dir)))
    modes = list(dict.fromkeys(modes))
    if not modes:
        raise BakeError("choose at least one mode to compare")
    ab = tuple(ab) if ab else tuple((modes * 2)[:2])
    if len(ab) != 2 or any(m not in modes for m in ab):
        raise BakeError(f"the A/B split takes two of the compared modes ({', '.join(modes)}), got {ab}")
    if not (math.isfinite(heat_scale) and heat_scale > 0):
        raise BakeError(f"heat_scale must be a positive number, got {heat_scale}")
    wanted = list(dict.fromkeys(modes + [reference]))
    files = {m: _frame_file(bake_dir, m, frame) for m in wanted}

    remove_comparison()
    images = {m: _owned_image(f"FFMIP {m}", path=p) for m, p in files.items()}
    width, height = images[reference].size
    for m, image in images.items():
        if tuple(image.size) != (width, height):
            raise BakeError(f"bake {m!r} is {tuple(image.size)}, the reference {(width, height)}: bake them together")
    layout = comparison.SheetLayout(width, height, len(modes))

    scene = bpy.data.scenes.new(SCENE_NAME)
    scene[OWNED] = 1
    scene["ffmip_bake_dir"] = str(bake_dir)
    scene.render.resolution_x, scene.render.resolution_y = layout.size
    scene.render.resolution_percentage = 100
    scene.render.use_compositing = True
    scene.frame_current = frame
    tree = _new_compositor_tree(scene)

    sources = {}
    for m, image in images.items():
        node = _new(tree, "CompositorNodeImage")
        node.image, node.label = image, m
        node["ffmip_mode"] = m
        sources[m] = node.outputs["Image"]

    heats = {m: _heat(tree, sources[m], sources[reference], heat_scale) for m in modes if m != reference}
    split = _split(tree, sources[ab[0]], sources[ab[1]], width)

    canvas = _new(tree, "CompositorNodeImage")
    canvas.image = _owned_image("FFMIP comparison canvas", size=layout.size)
    sheet = canvas.outputs["Image"]
    for column, m in enumerate(modes):
        sheet = _over(tree, sheet, _translate(tree, sources[m], layout.offset(column, 0)))
        if m in heats:
            sheet = _over(tree, sheet, _translate(tree, heats[m], layout.offset(column, 1)))
    tree.links.new(sheet, _composite_input(tree))

    panels = {m: sources[m] for m in modes}
    panels.update({f"heat_{m}": h for m, h in heats.items()})
    panels[f"ab_{ab[0]}_{ab[1]}"] = split
    panels["sheet"] = sheet
    names = list(panels)
    scene["ffmip_panels"] = names
    slots = _file_output(tree, Path(output_dir or tempfile.gettempdir()), [f"p{k:02d}_" for k in range(len(names))])
    for slot, name in zip(slots, names):
        tree.links.new(panels[name], slot)
    return scene


def render_comparison(scene, out, frames) -> ComparisonResult:
    """Renders the comparison scene once per frame and files each panel as
    ``out/<panel>/frame_NNNN.exr``. The File Output nodes write into a
    staging folder inside ``out``; each file is moved into place whole."""
    if not scene.get(OWNED):
        raise BakeError(f"scene {scene.name!r} is not an ffmip comparison")
    out = Path(bpy.path.abspath(str(out)))
    bake_dir = Path(scene["ffmip_bake_dir"])
    names = list(scene["ffmip_panels"])
    tree = _compositor_tree(scene)
    image_nodes = [n for n in tree.nodes if n.get("ffmip_mode")]
    output = next(n for n in tree.nodes if n.bl_idname == "CompositorNodeOutputFile")
    result = ComparisonResult(scene=scene, panels={n: [] for n in names})
    out.mkdir(parents=True, exist_ok=True)
    for frame in frames:
        paths = {n["ffmip_mode"]: _frame_file(bake_dir, n["ffmip_mode"], frame) for n in image_nodes}
        staging = Path(tempfile.mkdtemp(prefix=".ffmip-compare-", dir=out))
        try:
            for node in image_nodes:
                node.image.filepath = str(paths[node["ffmip_mode"]])
                node.image.reload()
            if _BLENDER_5:
                output.directory = str(staging) + "/"
            else:
                output.base_path = str(staging) + "/"
            scene.frame_current = frame
            bpy.ops.render.render(write_still=False, scene=scene.name)
            for k, name in enumerate(names):
                written = sorted(staging.glob(f"p{k:02d}_*.exr"))
                if len(written) != 1:
                    raise RuntimeError(f"the compositor wrote {len(written)} files for panel {name!r}, not one")
                target = out / name / f"{frame_name(frame)}.exr"
                target.parent.mkdir(parents=True, exist_ok=True)
                written[0].replace(target)
                result.panels[name].append(target)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return result
