"""``ffmip.write_farm_job``: writes the scene's bake as an Open Job
Description job (``ffmip.farm``) into ``<output>/farm-job/``."""

from __future__ import annotations

from pathlib import Path

import bpy

from ...errors import BakeError, Error


class FFMIP_OT_write_farm_job(bpy.types.Operator):
    """Write the bake as a render-farm job (Open Job Description: openjd run, or deadline bundle submit), one task per chunk of frames"""

    bl_idname = "ffmip.write_farm_job"
    bl_label = "Write Farm Job"
    bl_options = {"REGISTER"}

    chunk: bpy.props.IntProperty(name="Frames per Task", default=24, min=1, description="Frames each farm task bakes")

    def execute(self, context):
        from ... import farm

        scene = context.scene
        try:
            if not bpy.data.filepath:
                raise BakeError("save the .blend first: the farm opens it from disk")
            # Background bpy 4.x reports every file as dirty, saved or not; the check is the GUI's.
            if bpy.data.is_dirty and not bpy.app.background:
                raise BakeError("save the .blend first: the farm bakes the file as saved, not these unsaved changes")
            kw = scene.ffmip.bake_kwargs(context)
            frames = kw["frames"] or [scene.frame_current]
            args = farm.bake_arguments(
                image=kw["image"].name, modes=kw["modes"], camera=kw["camera"].name if kw["camera"] else None,
                objects=kw["objects"], uv_map=kw["uv_map"], wrap=kw["wrap"],
                options={k: v for k, v in kw.items() if k in farm.FIELD_NAMES})
            out = Path(kw["out"])
            template = farm.write_bundle(out / "farm-job", scene=bpy.data.filepath, out=out,
                                         frames=f"{frames[0]}-{frames[-1]}", chunk=self.chunk, bake_args=args)
        except Error as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"wrote the farm job {template.parent} (see its README.md)")
        return {"FINISHED"}


classes = (FFMIP_OT_write_farm_job,)
