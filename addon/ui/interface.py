"""The ffmip panels: Properties editor > Render, and the shader editor's
sidebar tab "ffmip"; each with an "Advanced Options" sub-panel holding the
filter options beyond BASIC_OPTIONS and a "Results" sub-panel with what to
do with a bake (show it in renders, compare the modes). Both draw the same
settings (``Scene.ffmip``)."""

from __future__ import annotations

import bpy

from . import properties

# The filter options shown in the main panel; the others go to the sub-panel.
BASIC_OPTIONS = ("M", "snapping")


def draw_settings(layout, context) -> None:
    """The bake's settings, the Bake button (or the running bake's progress
    bar) and Open Output Folder."""
    s = context.scene.ffmip
    layout.use_property_split = True
    layout.use_property_decorate = False
    col = layout.column()
    col.prop(s, "image")
    col.prop(s, "targets")
    if s.targets == "COLLECTION":
        col.prop(s, "collection")
    col.prop(s, "uv_map")
    col.prop(s, "camera")
    col.separator()
    col.prop(s, "use_default_modes")
    modes = col.column()
    modes.enabled = not s.use_default_modes
    modes.prop(s, "modes")
    for name in BASIC_OPTIONS:
        if name in properties.OPTION_NAMES:
            col.prop(s, name)
    col.prop(s, "wrap")
    col.separator()
    col.prop(s, "use_frame_range")
    frames = col.column(align=True)
    frames.enabled = s.use_frame_range
    frames.prop(s, "frame_start")
    frames.prop(s, "frame_end")
    col.prop(s, "output_dir")

    progress = context.window_manager.ffmip_progress
    if progress.running:
        layout.progress(factor=progress.factor, type="BAR", text=progress.text)
        layout.label(text="Esc cancels after the current step", icon="INFO")
    else:
        layout.operator("ffmip.bake", icon="RENDER_STILL")
    layout.operator("ffmip.open_output_folder", icon="FILE_FOLDER")


def draw_advanced(layout, context) -> None:
    """Every filter option not in BASIC_OPTIONS."""
    s = context.scene.ffmip
    layout.use_property_split = True
    layout.use_property_decorate = False
    col = layout.column()
    for name in properties.OPTION_NAMES:
        if name not in BASIC_OPTIONS:
            col.prop(s, name)


def draw_results(layout, context) -> None:
    """The operators that use a finished bake."""
    col = layout.column(align=True)
    col.operator("ffmip.apply_to_materials", icon="MATERIAL")
    col.operator("ffmip.remove_from_materials", icon="X")
    col = layout.column(align=True)
    col.operator("ffmip.compare_in_compositor", icon="NODE_COMPOSITING")
    col.operator("ffmip.render_comparison_sheet", icon="IMAGE_DATA")
    layout.operator("ffmip.write_farm_job", icon="NETWORK_DRIVE")
    layout.operator("ffmip.open_report", icon="URL")


class _Settings:
    bl_label = "ffmip Bake"

    def draw(self, context):
        draw_settings(self.layout, context)


class _Advanced:
    bl_label = "Advanced Options"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_advanced(self.layout, context)


class _Results:
    bl_label = "Results"

    def draw(self, context):
        draw_results(self.layout, context)


class _RenderProperties:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"


class _ShaderEditorSidebar:
    bl_space_type = "NODE_EDITOR"
    bl_region_type = "UI"
    bl_category = "ffmip"

    @classmethod
    def poll(cls, context):
        return getattr(context.space_data, "tree_type", None) == "ShaderNodeTree"


class FFMIP_PT_render(_Settings, _RenderProperties, bpy.types.Panel):
    pass


class FFMIP_PT_render_advanced(_Advanced, _RenderProperties, bpy.types.Panel):
    bl_parent_id = "FFMIP_PT_render"


class FFMIP_PT_render_results(_Results, _RenderProperties, bpy.types.Panel):
    bl_parent_id = "FFMIP_PT_render"


class FFMIP_PT_shader_editor(_Settings, _ShaderEditorSidebar, bpy.types.Panel):
    pass


class FFMIP_PT_shader_editor_advanced(_Advanced, _ShaderEditorSidebar, bpy.types.Panel):
    bl_parent_id = "FFMIP_PT_shader_editor"


class FFMIP_PT_shader_editor_results(_Results, _ShaderEditorSidebar, bpy.types.Panel):
    bl_parent_id = "FFMIP_PT_shader_editor"


classes = (FFMIP_PT_render, FFMIP_PT_render_advanced, FFMIP_PT_render_results,
           FFMIP_PT_shader_editor, FFMIP_PT_shader_editor_advanced, FFMIP_PT_shader_editor_results)
