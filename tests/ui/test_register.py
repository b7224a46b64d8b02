"""Registering and unregistering the add-on leaves nothing behind."""

import pytest

bpy = pytest.importorskip("bpy", reason="needs the bpy module: pip install bpy")

import ffmip.ui
from ffmip.blender import cli
from ffmip.ui import interface, operators


def _ours():
    """Every registered type, operator and property of ours."""
    types = {n for n in dir(bpy.types) if n.startswith("FFMIP_")}  # operators and panels show here
    types |= {c.__name__ for c in ffmip.ui._classes() if c.is_registered}  # property groups, preferences
    props = {f"{owner.__name__}.{p}" for owner in (bpy.types.Scene, bpy.types.WindowManager)
             for p in owner.bl_rna.properties.keys() if p.startswith("ffmip")}
    ops = set()
    for name in ("bake", "open_output_folder"):
        try:
            getattr(bpy.ops.ffmip, name).get_rna_type()
            ops.add(name)
        except KeyError:
            pass
    return types, props, ops


def test_register_unregister_leaves_nothing(blank):
    assert _ours() == (set(), set(), set())
    ffmip.ui.register()
    try:
        types, props, ops = _ours()
        want = {c.__name__ for c in ffmip.ui._classes()}
        assert {"FFMIP_OT_bake", "FFMIP_PT_render", "FFMIP_PT_shader_editor", "FFMIP_SceneSettings",
                "FFMIP_Preferences"} <= want
        assert types == want
        assert props == {"Scene.ffmip", "WindowManager.ffmip_progress"}
        assert ops == {"bake", "open_output_folder"}
        if hasattr(bpy.utils, "register_cli_command"):
            assert cli._handle is not None
        with pytest.raises(RuntimeError, match="already registered"):
            ffmip.ui.register()
    finally:
        ffmip.ui.unregister()
    assert _ours() == (set(), set(), set())
    assert cli._handle is None
    # Disable, then enable again.
    ffmip.ui.register()
    assert _ours()[2] == {"bake", "open_output_folder"}
    ffmip.ui.unregister()
    assert _ours() == (set(), set(), set())


def test_classes_in_order():
    """Every operator module's classes are registered; sub-panels after their parents."""
    import importlib

    names = [c.__name__ for c in ffmip.ui._classes()]
    for module in operators.MODULES:
        classes = importlib.import_module(f"ffmip.ui.operators.{module}").classes
        assert classes and all(c.__name__ in names for c in classes)
    children = [c for c in interface.classes if getattr(c, "bl_parent_id", "")]
    assert len(children) == 2
    for child in children:
        assert names.index(child.bl_parent_id) < names.index(child.__name__)


def test_settings_survive_unregister_and_save(blank, tmp_path):
    ffmip.ui.register()
    try:
        img = bpy.data.images.new("tex", 4, 4)
        img.use_fake_user = True  # kept by the save though nothing uses it but the settings
        s = bpy.context.scene.ffmip
        s.image, s.output_dir, s.use_frame_range, s.frame_end = img, "/tmp/somewhere/", True, 12
        s.modes = {"ffm", "ewa"}
        s.M = "32"
    finally:
        ffmip.ui.unregister()
    # Saved with the .blend while unregistered, read back after registering again.
    path = tmp_path / "settings.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    blank.reset()
    ffmip.ui.register()
    try:
        assert bpy.context.scene.ffmip.output_dir == "//ffmip/"
        bpy.ops.wm.open_mainfile(filepath=str(path))
        s = bpy.context.scene.ffmip
        assert (s.image.name, s.output_dir, s.use_frame_range, s.frame_end) == ("tex", "/tmp/somewhere/", True, 12)
        assert s.modes == {"ffm", "ewa"} and s.M == "32"
    finally:
        ffmip.ui.unregister()


def test_preferences_under_the_extension_package(blank, tmp_path, monkeypatch):
    """With a package, the preferences register under it and the table cache
    moves to the folder they name (else the extension's user folder)."""
    calls, asked = [], []
    monkeypatch.setattr(ffmip.ui.preferences, "set_cache_directory", calls.append)
    # Blender's real one writes into the user's config folder (and wants a bl_ext.* package).
    monkeypatch.setattr(bpy.utils, "extension_path_user",
                        lambda package, path="", create=False: asked.append((package, path, create)) or "/ext/cache")
    addon = bpy.context.preferences.addons.new()
    addon.module = "ffmip_test_extension"
    try:
        ffmip.ui.register("ffmip_test_extension")
        try:
            prefs = bpy.context.preferences.addons["ffmip_test_extension"].preferences
            assert type(prefs).__name__ == "FFMIP_Preferences"
            assert prefs.threads == 0 and prefs.default_modes == set(ffmip.ui.preferences.DEFAULT_MODES)
            assert calls == ["/ext/cache"] and asked == [("ffmip_test_extension", "cache", True)]
            prefs.cache_dir = str(tmp_path)
            assert calls[-1] == str(tmp_path)
            prefs.threads, prefs.default_modes = 3, {"ewa"}
            kwargs_modes = bpy.context.scene.ffmip.bake_modes(bpy.context)
            assert kwargs_modes == ["ewa"]
        finally:
            ffmip.ui.unregister()
    finally:
        bpy.context.preferences.addons.remove(addon)
    assert ffmip.ui.preferences.FFMIP_Preferences.bl_idname == "ffmip_test_extension"
    ffmip.ui.register()
    assert ffmip.ui.preferences.FFMIP_Preferences.bl_idname == "ffmip"
    ffmip.ui.unregister()
