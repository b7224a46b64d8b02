"""The core and the command line load without bpy; the Blender commands say
what they need."""

import subprocess
import sys

BLOCK_BPY = "import sys; sys.modules['bpy'] = None\n"  # makes `import bpy` raise ImportError


def _run(code):
    return subprocess.run([sys.executable, "-c", BLOCK_BPY + code], capture_output=True, text=True, timeout=120)


def test_core_and_cli_import_without_bpy():
    r = _run("import ffmip, ffmip.bake, ffmip.io, ffmip.blender, ffmip.blender.cli, ffmip.__main__\n"
             "assert 'bpy' not in sys.modules or sys.modules['bpy'] is None\nprint('ok')")
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_blender_commands_explain_missing_bpy():
    r = _run("from ffmip.__main__ import main\nsys.exit(main(['demo', '--out', '/nonexistent/never']))")
    assert r.returncode == 2
    assert "needs Blender's Python module: pip install bpy" in r.stderr
