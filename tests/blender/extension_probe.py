"""Installs the extension zip into a bare bpy module and reports what happened
(run by test_extension.py in a subprocess, one per Blender version).

Usage: python extension_probe.py ZIP USER_RESOURCES OUT [DISTRIBUTION ...]

Sets BLENDER_USER_RESOURCES to USER_RESOURCES before ``import bpy``, installs
and enables ZIP through Blender's extension install, bakes a small scene into
OUT through the operator ``ffmip.bake``, disables and uninstalls it, and prints one line
``PROBE {json}`` with the facts the test checks, among them where each
DISTRIBUTION (the runtime dependencies the zip bundles) was installed. It asserts nothing itself, so
the test can say which fact is wrong.
"""

import importlib.metadata
import json
import math
import os
import sys
import time

zip_path, user_resources, out, *distributions = sys.argv[1:]
os.environ["BLENDER_USER_RESOURCES"] = user_resources

import bpy  # noqa: E402 - after BLENDER_USER_RESOURCES: bpy reads it on import
import addon_utils  # noqa: E402 - on sys.path once bpy is imported

MODULE = "bl_ext.user_default.ffmip"
facts = {"blender": bpy.app.version_string, "python": sys.version.split()[0]}


def ours_registered() -> list[str]:
    """Names of our classes and properties that Blender still knows."""
    left = [name for name in dir(bpy.types) if name.startswith("FFMIP_")]
    for owner, name in ((bpy.types.Scene, "ffmip"), (bpy.types.WindowManager, "ffmip_progress")):
        if hasattr(owner, name):
            left.append(f"{owner.__name__}.{name}")
    return left


def probe_cli_command() -> None:
    """Registers and removes a command line ``ffmip``: Blender prints
    'registered duplicate command "ffmip"' if one was registered already (the
    test counts those lines)."""
    handle = bpy.utils.register_cli_command("ffmip", lambda argv: 0)
    bpy.utils.unregister_cli_command(handle)


facts["registered_before"] = ours_registered()
t0 = time.perf_counter()
bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
facts["install_s"] = time.perf_counter() - t0
facts["enabled"] = MODULE in bpy.context.preferences.addons

import ffmip  # noqa: E402 - from the extension's site-packages, or the test fails

facts["ffmip_file"] = ffmip.__file__
facts["distributions"] = {name: str(importlib.metadata.distribution(name).locate_file("")) for name in distributions}
facts["ffmip_version"] = ffmip.__version__
facts["registered_enabled"] = ours_registered()
probe_cli_command()

from ffmip import synthetic  # noqa: E402
from ffmip.blender import scenes  # noqa: E402

# A checkerboard plane seen at a slant. Not scenes.checkerboard(): its reset()
# loads factory settings, which disables the extension and deletes its wheels;
# an empty home file keeps the preferences.
bpy.ops.wm.read_homefile(use_empty=True)
scene = bpy.context.scene
scenes.set_render(scene, 48, 32)
image = scenes.image_from_array("checkerboard", synthetic.checkerboard(64, 8))
scenes.grid_plane("ground", 8.0, 8.0, uv_scale=(4.0, 4.0), material=scenes.textured_material("checkerboard", image))
scenes.add_camera(location=(0.0, -5.0, 2.0), rotation=(math.radians(70.0), 0.0, 0.0), angle_deg=50.0)
settings = scene.ffmip
settings.image = image
settings.use_default_modes = False
settings.modes = {"trilinear", "ffm"}
settings.output_dir = out
t0 = time.perf_counter()
facts["bake_result"] = sorted(bpy.ops.ffmip.bake())
facts["bake_s"] = time.perf_counter() - t0
cache = bpy.utils.extension_path_user(MODULE, path="cache")
facts["cache_dir"] = cache
facts["cache_files"] = sorted(os.listdir(cache)) if os.path.isdir(cache) else []

addon_utils.disable(MODULE, default_set=True)
facts["enabled_after_disable"] = MODULE in bpy.context.preferences.addons
directory = next(r.directory for r in bpy.context.preferences.extensions.repos if r.module == "user_default")
bpy.ops.extensions.package_uninstall(repo_directory=directory, pkg_id="ffmip")
facts["installed_after_uninstall"] = os.path.exists(os.path.join(directory, "ffmip"))
facts["registered_after"] = ours_registered()
probe_cli_command()
print("PROBE " + json.dumps(facts), flush=True)
if bpy.app.version < (4, 5, 0):
    # bpy 4.2 crashes in its exit-time destructors (SpaceType's, after Python's
    # finalisation) once a PointerProperty with a poll callback has been
    # registered, as FFMIP_SceneSettings.camera is; 4.5 and 5.3 do not.
    # Everything is checked by now: leave without the destructors.
    sys.stderr.flush()
    os._exit(0)
