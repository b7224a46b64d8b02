"""Frame-sharded bakes on a render farm, as an Open Job Description job.

``python -m ffmip farm scene.blend --frames 1-240 --chunk 24 --out DIR ...``
writes a job bundle (``template.json`` in the 2023-09 template schema,
``parameter_values.json`` with this machine's paths, ``README.md``) that AWS Deadline Cloud submits as
it is (``deadline bundle submit BUNDLE``) and ``openjd run`` runs locally:

- step **Bake**: one task per frame chunk (the task parameter ``Frames``,
  e.g. ``25-48``), each running the ordinary ``bake`` on its frames with the
  bake arguments given to ``farm``, into ``OUT/.chunks/<Frames>/``, a folder
  no other task writes; the task first empties that folder, so a task that
  was killed and runs again writes the same files and leaves no partial one.
- step **Merge**, after every chunk: ``farm-merge`` checks that every chunk is
  there with the same modes, options and view, and writes
  ``OUT/<mode>/frame_NNNN.{exr,png}`` and one ``stats.json`` per mode: the
  files a single-machine bake of the same frames writes (byte for byte with
  ``--no-timing``).

The worker runs either a Python that has ffmip and the ``bpy`` module
(``Worker=python``, ``Python=...``) or a Blender with the extension installed
(``Worker=blender``, ``Blender=...``: ``blender -b FILE -c ffmip bake ...``);
both are job parameters. The tasks' scripts are bash (Linux workers).
"""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path

from . import bake as writer
from . import io
from .errors import BakeError
from .options import FIELDS, flag

#: The filter options' names (FilterOptions fields), for picking them out of bake settings.
FIELD_NAMES = frozenset(f["name"] for f in FIELDS)

CHUNKS_DIR = ".chunks"
TEMPLATE_SCHEMA = "jobtemplate-2023-09"


class FarmError(BakeError):
    """A farm bundle cannot be written or merged as asked; the message says why."""


# ---- Frames and chunks -------------------------------------------------------------------


def parse_frame_range(spec: str) -> list[int]:
    """"N", "A-B" or "A-B:STEP" -> the frames, in order. (The bake's "scene"
    needs the .blend open; a farm job names its frames.)"""
    s = str(spec).strip()
    try:
        body, _, step_text = s.partition(":")
        step = int(step_text) if step_text else 1
        k = body.find("-", 1)
        first, last = (int(body[:k]), int(body[k + 1 :])) if k > 0 else (int(body), int(body))
    except ValueError:
        raise FarmError(f"--frames must be N, A-B or A-B:STEP, got {spec!r}") from None
    if step < 1 or last < first:
        raise FarmError(f"--frames {spec!r}: need A <= B and STEP >= 1")
    return list(range(first, last + 1, step))


def chunk_specs(frames: list[int], chunk: int) -> list[str]:
    """The frames cut into runs of ``chunk`` frames, each as a frame spec the
    bake takes ("A-B" or "A-B:STEP")."""
    if chunk < 1:
        raise FarmError(f"--chunk must be at least 1 frame, got {chunk}")
    step = frames[1] - frames[0] if len(frames) > 1 else 1
    specs = []
    for k in range(0, len(frames), chunk):
        part = frames[k : k + chunk]
        spec = f"{part[0]}-{part[-1]}"
        specs.append(spec if step == 1 else f"{spec}:{step}")
    return specs


# ---- The job bundle ----------------------------------------------------------------------

_BAKE_SCRIPT = """\
#!/usr/bin/env bash
# One chunk of the bake: $1 worker (python|blender), $2 its executable,
# $3 the .blend, $4 the output folder, $5 the chunk's frames.
set -euo pipefail
worker=$1 exe=$2 scene=$3 out=$4 frames=$5
chunk="$out/{chunks}/$frames"
rm -rf -- "$chunk"   # this task's own folder only: a re-run starts clean
mkdir -p -- "$chunk"
if [ "$worker" = blender ]; then
    "$exe" -b "$scene" -c ffmip bake --frames "$frames" --out "$chunk" {args}
else
    "$exe" -m ffmip bake "$scene" --frames "$frames" --out "$chunk" {args}
fi
"""

_MERGE_SCRIPT = """\
#!/usr/bin/env bash
# Merges the chunks: $1 worker (python|blender), $2 its executable, $3 the output folder.
set -euo pipefail
worker=$1 exe=$2 out=$3
if [ "$worker" = blender ]; then
    "$exe" -b -c ffmip farm-merge "$out" --chunks {chunks}
else
    "$exe" -m ffmip farm-merge "$out" --chunks {chunks}
fi
"""


def _step_script(data: str, args: list[str]) -> dict:
    return {
        "actions": {"onRun": {"command": "bash", "args": ["{{Task.File.Run}}", *args]}},
        "embeddedFiles": [{"name": "Run", "type": "TEXT", "data": data}],
    }


def job_template(name: str, chunks: list[str], bake_args: list[str]) -> dict:
    """The Open Job Description job template (2023-09 schema) as a dict. The
    scene and output paths are parameters without defaults (the schema
    allows only defaults inside the bundle folder); the bundle's
    parameter_values.json gives them."""
    worker_args = ["{{Param.Worker}}", "{{Param.Executable}}"]
    bake = _BAKE_SCRIPT.format(chunks=CHUNKS_DIR, args=" ".join(shlex.quote(a) for a in bake_args))
    merge = _MERGE_SCRIPT.format(chunks=shlex.quote(",".join(chunks)))
    return {
        "specificationVersion": TEMPLATE_SCHEMA,
        "name": name,
        "parameterDefinitions": [
            {"name": "SceneFile", "type": "PATH", "objectType": "FILE", "dataFlow": "IN",
             "description": "The .blend to bake."},
            {"name": "OutputDir", "type": "PATH", "objectType": "DIRECTORY", "dataFlow": "OUT",
             "description": "The bake's output folder (OUT/<mode>/frame_NNNN.exr, stats.json)."},
            {"name": "Worker", "type": "STRING", "allowedValues": ["python", "blender"], "default": "python",
             "description": "python: a Python with ffmip and the bpy module; blender: a Blender with the "
                            "ffmip extension installed."},
            {"name": "Executable", "type": "STRING", "default": "python3", "minLength": 1,
             "description": "The worker's Python (Worker=python) or Blender executable (Worker=blender)."},
        ],
        "steps": [
            {
                "name": "Bake",
                "parameterSpace": {"taskParameterDefinitions": [{"name": "Frames", "type": "STRING", "range": chunks}]},
                "script": _step_script(bake, [*worker_args, "{{Param.SceneFile}}", "{{Param.OutputDir}}",
                                              "{{Task.Param.Frames}}"]),
            },
            {
                "name": "Merge",
                "dependencies": [{"dependsOn": "Bake"}],
                "script": _step_script(merge, [*worker_args, "{{Param.OutputDir}}"]),
            },
        ],
    }


_README = """\
# ffmip farm job: {name}

Bakes frames {frames} of `{scene}` in {n} chunks of up to {chunk} frames, then merges them
into `{out}` (the files a single-machine bake writes). Written by `python -m ffmip farm`.

Run it locally (`pip install openjd-cli`), with a Python that has ffmip and the bpy module:

    openjd run template.json --step Bake  -p SceneFile={scene} -p OutputDir={out} -p Executable=python3
    openjd run template.json --step Merge -p SceneFile={scene} -p OutputDir={out} -p Executable=python3

Submit it to AWS Deadline Cloud: `deadline bundle submit {bundle}` (the `deadline` package;
`--parameter Worker=blender --parameter Executable=/path/to/blender` for workers with Blender
and the ffmip extension installed instead of a Python with the bpy module); it reads the
scene and output paths from `parameter_values.json`, which holds this machine's: map them for
your workers (Deadline's path mapping, or `--parameter SceneFile=...`).

Bake arguments passed to every chunk: `{args}`
"""


def write_bundle(bundle, *, scene, out, frames: str, chunk: int, bake_args: list[str]) -> Path:
    """Writes the job bundle folder ``bundle`` and returns its template's path.

    Args:
        bundle: the folder to write (created; our three files replaced).
        scene: the .blend to bake (made absolute).
        out: the bake's output folder (made absolute).
        frames: "A-B" or "A-B:STEP" (or "N").
        chunk: frames per task.
        bake_args: the arguments every chunk passes to ``bake`` after the
            scene, frames and output folder (modes, image, options, ...).
    """
    scene, out, bundle = Path(scene).resolve(), Path(out).resolve(), Path(bundle)
    if not scene.is_file():
        raise FarmError(f"no such .blend file: {scene}")
    frame_list = parse_frame_range(frames)
    chunks = chunk_specs(frame_list, chunk)
    name = f"ffmip bake {scene.stem} {frames}"
    template = job_template(name, chunks, bake_args)
    values = {"parameterValues": [{"name": "SceneFile", "value": str(scene)}, {"name": "OutputDir", "value": str(out)}]}
    readme = _README.format(name=name, frames=frames, scene=scene, n=len(chunks), chunk=chunk, out=out, bundle=bundle,
                            args=shlex.join(bake_args) or "(none)")
    for filename, text in (("template.json", json.dumps(template, indent=2) + "\n"),
                           ("parameter_values.json", json.dumps(values, indent=2) + "\n"),
                           ("README.md", readme)):
        io.atomic_write(bundle / filename, text.encode())
    return bundle / "template.json"


# ---- Merging the chunks ------------------------------------------------------------------


def _chunk_stats(chunk_dir: Path) -> dict[str, dict]:
    stats = {}
    for path in sorted(chunk_dir.glob("*/stats.json")):
        try:
            stats[path.parent.name] = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise FarmError(f"{path} is damaged ({e}); run that chunk again") from None
    return stats


def merge_chunks(out, chunks: list[str]) -> list[Path]:
    """Merges ``OUT/.chunks/<chunk>/`` for every chunk into ``OUT``: frame
    files copied into ``OUT/<mode>/``, one stats.json per mode with every
    chunk's frames in order. Refuses, naming them, chunks that are missing,
    incomplete, or baked with other modes, options or views than the first.
    Returns the files written."""
    out = Path(out)
    problems, per_chunk = [], {}
    for spec in chunks:
        chunk_dir = out / CHUNKS_DIR / spec
        stats = _chunk_stats(chunk_dir) if chunk_dir.is_dir() else {}
        if not stats:
            problems.append(f"chunk {spec}: missing (no {chunk_dir}/<mode>/stats.json)")
            continue
        want = parse_frame_range(spec)
        for mode, doc in stats.items():
            got = [f["frame"] for f in doc.get("frames", [])]
            if got != want:
                problems.append(f"chunk {spec}, mode {mode}: frames {got}, expected {want}")
        per_chunk[spec] = stats
    if per_chunk:
        first_spec, first = next(iter(per_chunk.items()))
        for spec, stats in per_chunk.items():
            if sorted(stats) != sorted(first):
                problems.append(f"chunk {spec}: modes {sorted(stats)}, chunk {first_spec} has {sorted(first)}")
                continue
            for mode, doc in stats.items():
                head = {k: v for k, v in doc.items() if k != "frames"}
                if head != {k: v for k, v in first[mode].items() if k != "frames"}:
                    problems.append(f"chunk {spec}, mode {mode}: baked with other options, texture or view "
                                    f"than chunk {first_spec}")
    if problems:
        raise FarmError("cannot merge the farm bake:\n  " + "\n  ".join(problems))

    written = []
    for mode, first_doc in first.items():
        header = {k: v for k, v in first_doc.items() if k not in ("frames", "mode")}
        frames = []
        for spec, stats in per_chunk.items():
            frames += stats[mode]["frames"]
            for f in stats[mode]["frames"]:
                for suffix in (".exr", ".png"):
                    name = writer.frame_name(f["frame"]) + suffix
                    source = out / CHUNKS_DIR / spec / mode / name
                    if not source.is_file():
                        raise FarmError(f"chunk {spec}, mode {mode}: {name} is missing; run that chunk again")
                    io.atomic_write(out / mode / name, source.read_bytes())
                    written.append(out / mode / name)
        written.append(writer.write_stats(out, mode, header, frames))
    return written


# ---- Command line ------------------------------------------------------------------------


def _forwarded(parser: argparse.ArgumentParser, args: argparse.Namespace, skip: set[str]) -> list[str]:
    """The bake arguments in ``args`` that differ from their defaults, as a
    command line again (each flag once, values as given)."""
    line = []
    for action in parser._actions:
        if not action.option_strings or action.dest in skip or action.dest == "help":
            continue
        value = getattr(args, action.dest, action.default)
        if value == action.default:
            continue
        if isinstance(action, argparse.BooleanOptionalAction):  # --x / --no-x
            line.append(action.option_strings[0 if value else 1])
        elif isinstance(action, argparse._StoreTrueAction):
            line.append(action.option_strings[-1])
        else:
            line += [action.option_strings[-1], str(value)]
    return line


def bake_arguments(*, image: str, modes, camera: str | None = None, objects=None, uv_map: str | None = None,
                   wrap: str | None = None, options: dict | None = None) -> list[str]:
    """The ``bake`` command line (after the scene, frames and output folder)
    for these settings: what the add-on's Farm Job button passes to every
    chunk. ``options``: FilterOptions fields by name; those at their default
    are left out, so the bake's own defaults apply."""
    line = ["--image", image, "--modes", ",".join(modes)]
    for name, value in (("--camera", camera), ("--uv-map", uv_map), ("--wrap", wrap)):
        if value:
            line += [name, value]
    if objects:
        line += ["--objects", ",".join(objects)]
    defaults = {f["name"]: f["default"] for f in FIELDS}
    for name, value in (options or {}).items():
        if name == "threads":  # the worker's business, not the bake's result
            continue
        if value == defaults[name]:
            continue
        if isinstance(value, bool):
            line.append(flag(name) if value else "--no-" + flag(name)[2:])
        else:
            line += [flag(name), str(value)]
    return line


def add_commands(subparsers, bake_arguments) -> None:
    """Registers ``farm`` (and ``farm-merge``) on an argparse subparsers
    object; ``bake_arguments(parser)`` adds the bake's own arguments."""
    p = subparsers.add_parser("farm", help="write an Open Job Description job that bakes frame chunks on a farm")
    bake_arguments(p)
    p.add_argument("--chunk", type=int, default=24, help="frames per task (default 24)")
    p.add_argument("--bundle", help="the job bundle folder to write (default: OUT/farm-job)")
    p.set_defaults(func=_run_farm, _parser=p)
    m = subparsers.add_parser("farm-merge", help="merge a farm bake's chunks (the job's last step)")
    m.add_argument("out", help="the bake's output folder")
    m.add_argument("--chunks", required=True, help="comma-separated chunk frame specs, as the job lists them")
    m.set_defaults(func=_run_merge)


def _run_farm(args) -> int:
    if not args.blend:
        raise FarmError("give the .blend to bake: python -m ffmip farm scene.blend --frames A-B ...")
    if not args.frames:
        raise FarmError("give the frames to bake: --frames A-B")
    skip = {"blend", "frames", "out", "chunk", "bundle", "_parser"}
    for name in ("image_file", "options_from"):  # tasks run in a session folder of their own
        if getattr(args, name, None):
            setattr(args, name, str(Path(getattr(args, name)).resolve()))
    bake_args = _forwarded(args._parser, args, skip)
    bundle = Path(args.bundle) if args.bundle else Path(args.out) / "farm-job"
    template = write_bundle(bundle, scene=args.blend, out=args.out, frames=args.frames, chunk=args.chunk,
                            bake_args=bake_args)
    print(f"wrote the job bundle {bundle} ({template.name}); see its README.md to run or submit it")
    return 0


def _run_merge(args) -> int:
    chunks = [c.strip() for c in args.chunks.split(",") if c.strip()]
    written = merge_chunks(args.out, chunks)
    print(f"merged {len(chunks)} chunks into {args.out} ({len(written)} files)")
    return 0
