"""Speed of the Blender layer (prints medians as markdown; not a test).

    python benchmarks/footprints_blender.py [--repeat 5] [--threads 0]

1. footprints(): a 1920x1080 view of a 100,352-triangle terrain mesh (a
   224 x 224 quad grid, displaced, filling the view), split into the
   depsgraph/foreach_get gathering and the native rasteriser;
2. the 600x600 bake of every mode of the paper's checkerboard scene
   (python -m ffmip demo without its start-up): footprints, MipMap, all ten
   modes, EXR + PNG + stats.json writes;
3. the start-up it excludes: `import bpy` in a fresh interpreter;

then the Blender targets of ffmip's targets.toml beside (1) and (2).

    python benchmarks/footprints_blender.py --against 990891f [--repeat 2]

times two bakes with this build and with the build of commit REV instead
(benchmarks/revisions.py builds it once): the demo's 600x600 bake of every
mode, and a 1920x1080 bake of the same scene in trilinear, ffm, ffm_adaptive
and reference. Each bake runs in a child process per build (after one
untimed bake there, which builds and caches the tables), the builds taking
turns to go first; medians of --repeat such runs each.
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np


def _median(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def terrain(scenes, n=224):
    import bpy

    scene = scenes.reset()
    scenes.set_render(scene, 1920, 1080)
    xs = np.linspace(-10, 10, n + 1)
    X, Y = np.meshgrid(xs, xs)
    Z = 0.4 * np.sin(1.3 * X) * np.cos(0.9 * Y) + 0.15 * np.sin(3.1 * X + 2.0 * Y)
    verts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    k = (np.arange(n)[None, :] + (n + 1) * np.arange(n)[:, None]).ravel()
    faces = np.column_stack([k, k + 1, k + n + 2, k + n + 1])
    me = bpy.data.meshes.new("terrain")
    me.vertices.add(len(verts))
    me.vertices.foreach_set("co", verts.astype(np.float32).ravel())
    me.loops.add(faces.size)
    me.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
    me.polygons.add(len(faces))
    me.polygons.foreach_set("loop_start", np.arange(0, faces.size, 4, dtype=np.int32))
    if "loop_total" in me.polygons[0].bl_rna.properties and not me.polygons[0].bl_rna.properties["loop_total"].is_readonly:
        me.polygons.foreach_set("loop_total", np.full(len(faces), 4, np.int32))
    uv = me.uv_layers.new(name="UVMap")
    corner = verts[faces.ravel(), :2] / 20 + 0.5
    uv.data.foreach_set("uv", (corner * 8).astype(np.float32).ravel())
    me.update()
    me.validate()
    ob = bpy.data.objects.new("terrain", me)
    scene.collection.objects.link(ob)
    scenes.add_camera(location=(0, -11, 4.5), rotation=(math.radians(62), 0, 0), lens=24.0, clip=(0.01, 200))
    bpy.context.view_layer.update()
    return scene


# One bake in a child process: `python -c BAKE_CHILD WHICH THREADS` prints the
# timed bake's seconds, whole and per mode's filter step, as JSON. The API it
# uses is the same in every revision --against is meant for.
BAKE_CHILD = r"""
import json, sys, tempfile, time
from ffmip.blender import bake, scenes
which, threads = sys.argv[1], int(sys.argv[2])
scene = scenes.checkerboard()
if which == "four_1920":
    scenes.set_render(scene, 1920, 1080)
modes = "all" if which == "all_600" else "trilinear,ffm,ffm_adaptive,reference"
with tempfile.TemporaryDirectory() as tmp:
    run = lambda: bake.bake_scene(scene, out=tmp, image="checkerboard", modes=modes, threads=threads, progress=False)
    run()
    t0 = time.perf_counter()
    res = run()
    seconds = time.perf_counter() - t0
print(json.dumps({"bake_s": seconds, "pixels": int(res.mask.sum()),
                  "filter_s": {m: res.stats[m][-1]["timing"]["filter_s"] for m in res.modes}}))
"""

BAKES = {"all_600": "600x600, every mode", "four_1920": "1920x1080, trilinear, ffm, ffm_adaptive, reference"}


def bakes_against(revision: str, repeat: int, threads: int) -> int:
    """--against: each bake under this build and under `revision`'s, in turns."""
    import json

    import revisions

    old_site = revisions.install(revision)
    sha = revisions.resolve(revision)
    envs = {"this build": revisions.child_env(), sha[:10]: revisions.child_env(old_site)}
    print(f"# The Blender bakes before and after: this build against {sha[:10]} "
          f"({repeat} runs each, medians, threads={threads or 'all'})")
    for which, title in BAKES.items():
        runs = {name: [] for name in envs}
        for r in range(repeat):
            for name in (list(envs) if r % 2 == 0 else list(envs)[::-1]):
                out = subprocess.run([sys.executable, "-c", BAKE_CHILD, which, str(threads)], env=envs[name],
                                     capture_output=True, text=True)
                if out.returncode != 0:
                    sys.exit(f"the {which} bake failed under {name}:\n{out.stderr[-3000:]}")
                runs[name].append(json.loads(out.stdout.strip().splitlines()[-1]))
        new, old = (runs[name] for name in envs)
        print(f"\n## {title} ({new[0]['pixels']:,} pixels)\n")
        print(f"| step | {sha[:10]} s | this build s | speed-up |\n|---|---:|---:|---:|")
        rows = [("whole bake, files included", lambda x: x["bake_s"])]
        rows += [(f"filter: {m}", lambda x, m=m: x["filter_s"][m]) for m in new[0]["filter_s"]]
        for label, get in rows:
            a, b = statistics.median(map(get, old)), statistics.median(map(get, new))
            print(f"| {label} | {a:.3f} | {b:.3f} | {a / b:.2f}x |")
    return 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--against", metavar="REV", help="time the two bakes against the build of commit REV")
    args = p.parse_args()
    if args.against:
        return bakes_against(args.against, args.repeat, args.threads)

    import os

    import bpy

    import ffmip
    from ffmip import _native, metrics
    from ffmip.blender import bake, scene_footprints as fpm, scenes

    print(f"# ffmip {ffmip.__version__}: the Blender layer (bpy {bpy.app.version_string}, "
          f"Python {sys.version.split()[0]}, {os.cpu_count()} CPUs, medians of {args.repeat})")

    # 1. Footprints.
    scene = terrain(scenes)
    fp = fpm.footprints(scene, threads=args.threads)
    total, best = _median(lambda: fpm.footprints(scene, threads=args.threads), args.repeat)
    # The rasteriser alone, on the same triangles and camera.
    dg = bpy.context.evaluated_depsgraph_get()
    rays = fpm.camera_rays(scene, None, dg)
    ob = bpy.data.objects["terrain"].evaluated_get(dg)
    P, U = fpm._mesh_arrays(ob.data, None, "terrain")
    m = rays.world_to_camera @ np.array(ob.matrix_world, float)
    P = np.ascontiguousarray(P @ m[:3, :3].T + m[:3, 3])
    O = np.zeros(len(P), np.int32)
    raster, _ = _median(lambda: _native.rasterize(rays.width, rays.height, rays.rays, rays.projection, rays.clip_start,
                                                  rays.clip_end, P, U, O, args.threads), args.repeat)
    print(f"\n## footprints(): 1920x1080 view, {fp.triangles:,} triangles, {fp.mask.mean():.0%} of pixels see the mesh\n")
    print("| step | median s | best s |\n|---|---:|---:|")
    print(f"| footprints() | {total:.3f} | {best:.3f} |")
    print(f"| of which the native rasteriser | {raster:.3f} | |")

    # 2. The demo's bake.
    scene = scenes.checkerboard()
    with tempfile.TemporaryDirectory() as tmp:
        def run():
            bake.bake_scene(scene, out=tmp, image="checkerboard", modes="all", threads=args.threads, progress=False)

        run()  # tables built and cached once
        res = bake.bake_scene(scene, out=tmp, image="checkerboard", modes="all", threads=args.threads, progress=False)
        t_bake, best = _median(run, max(1, args.repeat // 2))
    print(f"\n## The demo's bake: 600x600 checkerboard, all {len(ffmip.MODES)} modes, {int(res.mask.sum()):,} pixels\n")
    print(f"Median {t_bake:.2f} s (best {best:.2f} s) of {max(1, args.repeat // 2)}, files written included. "
          "One bake's steps:\n")
    print("| step | ms |\n|---|---:|")
    print(f"| footprints | {res.stats['ffm'][-1]['timing']['footprints_s'] * 1000:.1f} |")
    for mode in res.modes:
        print(f"| filter: {mode} | {res.stats[mode][-1]['timing']['filter_s'] * 1000:.1f} |")

    # 3. Start-up, for scale.
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import bpy"], check=True)
    print(f"\nStart-up, excluded above: `import bpy` in a fresh interpreter {time.perf_counter() - t0:.2f} s.")

    measured = {"footprints_s": total, "bake_s": t_bake}
    print("\n## Targets\n\n| target | bound | measured s | holds |\n|---|---|---:|---|")
    for t in metrics.targets():
        if t.benchmark == "footprints_blender":
            value = t.value(lambda config, measure: measured[measure])
            print(f"| {t.text} | {t.bound()} | {value:.3f} | {'yes' if t.holds(value) else '**no**'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
