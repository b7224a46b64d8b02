"""Whether two builds filter to the same bits: every mode's outputs, saved and compared.

A speed change that should not change results is checked by saving the
outputs of the build before it and of the build after it, and comparing the
two files: every array must match to the bit. The outputs cover every mode
(and the FFM options that take other code paths) on two small textures with
1, 3 and 4 channels, under each wrap mode, over the standard footprint sets,
moved and scaled so that they cross the texture's edges and wrap seams.

    python benchmarks/same_bits.py save before.npz       # with the old build installed
    python benchmarks/same_bits.py save after.npz        # with the new one
    python benchmarks/same_bits.py compare before.npz after.npz

`compare` prints how many arrays differ, by configuration, and exits with 1
where any does. Colours, levels, texel counts and paths are all compared.

    python benchmarks/same_bits.py isas [--against 990891f] [--keep DIR]

`isas` saves the installed build's outputs once under each kernel set this
CPU runs (ffmip.supported_isas(); a child process each, FFMIP_ISA set) and
compares each to the baseline kernels' or, with --against REV, to the build
of commit REV's (benchmarks/revisions.py builds it once); it exits with 1
where any array differs. It takes save's --size, --footprints and --sets.

Expected differences against a build before issue 19's EWA and labelling
changes (docs/decisions.md, "Hostile input"): ewa's colours (its sums went
to double), and, from the canonical corner labelling, which changes the
float rounding of centres and sample points, supersample, footprint_assembly,
reference and ffm_adaptive (its two-window levels); all by rounding only.
990891f, the commit issue 16's speed targets name, is such a build: against
it those five modes differ, so the bits of a new kernel are checked against
a build after issue 19 (the commit the kernels start from).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np

# Every mode, and the FFM options that take code paths of their own.
CONFIGS = [
    ("nearest", {}),
    ("bilinear", {}),
    ("trilinear", {}),
    ("footprint_assembly", {}),
    ("ewa", {}),
    ("supersample", {}),
    ("reference", {}),
    ("ffm", {}),
    ("ffm", {"weights": "float"}),
    ("ffm", {"snapping": "integer"}),
    ("ffm", {"midline_width": 1.0}),
    ("ffm", {"collapsed": "box"}),
    ("ffm", {"M": 8}),
    ("ffm", {"M": 64, "snapping": "integer"}),
    ("ffm_adaptive", {}),
    ("ffm_adaptive", {"midline_width": 0.5}),
    ("ffm_exact", {}),
    ("ffm_exact", {"exact_window": "fit", "M": 8}),
]
FIELDS = ("colors", "level", "texels", "path")


def config_name(mode: str, options: dict) -> str:
    return " ".join([mode] + [f"{k}={v}" for k, v in sorted(options.items())])


def outputs(size: int, footprints: int, set_names: list[str] | None = None) -> dict[str, np.ndarray]:
    """Every config's outputs on a size x size texture over the standard sets
    (all, or those named; the random ones have `footprints` quads each),
    keyed "texture/channels/wrap/set/config/field"."""
    import ffmip
    from ffmip import synthetic

    sets = synthetic.standard_sets(size, n=footprints)
    if set_names:
        sets = {name: sets[name] for name in set_names}
    out = {}
    for texture in ("value_noise", "checkerboard"):
        for channels in (4, 3, 1):
            texels = getattr(synthetic, texture)(size, channels=channels)
            for wrap in ("repeat", "clamp", "black"):
                mip = ffmip.MipMap(texels, wrap=wrap)
                for set_name, quads in sets.items():
                    # Four periods wide and shifted off the origin: footprints
                    # cross the edges and the repeat seams.
                    moved = quads * 4 - 1.3
                    for mode, options in CONFIGS:
                        result = ffmip.filter(mip, moved, mode, threads=2, **options)
                        key = f"{texture}/{channels}/{wrap}/{set_name}/{config_name(mode, options)}"
                        for field in FIELDS:
                            out[f"{key}/{field}"] = getattr(result, field)
    return out


def compare(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> list[str]:
    """Keys whose arrays differ in any bit (NaN equal to NaN), or that one side lacks."""
    keys = sorted(set(a) | set(b))
    return [k for k in keys if k not in a or k not in b or not np.array_equal(a[k], b[k], equal_nan=True)]


def load(path) -> dict[str, np.ndarray]:
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def print_differences(a: dict[str, np.ndarray], b: dict[str, np.ndarray], what: str = "") -> bool:
    """Prints how many arrays of ``a`` and ``b`` differ, by config (``what``
    names the pair); whether any does."""
    bad = compare(a, b)
    print(f"{what}{len(set(a) | set(b))} arrays; {len(bad)} differ")
    for config, count in sorted(Counter(k.rsplit("/", 1)[0].split("/", 4)[4] for k in bad).items()):
        print(f"  {config}: {count}")
    return bool(bad)


def save_in_child(out: Path, save_args: list[str], env: dict[str, str]) -> None:
    """``same_bits.py save out save_args`` in a child process with environment
    ``env`` (the build and FFMIP_ISA it picks)."""
    run = subprocess.run([sys.executable, __file__, "save", str(out), *save_args], capture_output=True, text=True,
                         env=env)
    if run.returncode != 0:
        raise RuntimeError(f"same_bits.py save failed (FFMIP_ISA={env.get('FFMIP_ISA', '')}):\n{run.stderr[-3000:]}")


def isas(save_args: list[str], folder: Path, against: str | None = None) -> int:
    """The ``isas`` command: saves under every ISA the installed build runs
    here into ``folder`` and compares each to baseline's outputs, or to those
    of commit ``against``'s build; 1 where any array differs."""
    import ffmip
    import revisions  # this folder is on sys.path when a script here runs

    names = getattr(ffmip, "supported_isas", lambda: [])()
    if not names:
        print("this build has no run-time ISA dispatch (no ffmip.supported_isas()): nothing to compare")
        return 0
    files = {}
    for isa in names:
        env = revisions.child_env(isa=isa)
        runs = revisions.isa_of(env)
        if runs != isa:
            raise RuntimeError(f"FFMIP_ISA={isa}, but ffmip.isa() says {runs}")
        files[isa] = folder / f"{isa}.npz"
        save_in_child(files[isa], save_args, env)
    if against:
        base = f"{revisions.resolve(against)[:9]} (--against {against})"
        files[base] = folder / "against.npz"
        save_in_child(files[base], save_args, revisions.child_env(revisions.install(against)))
    else:
        base = "baseline"
    reference = load(files[base])
    differ = [print_differences(reference, load(files[isa]), f"{isa} against {base}: ") for isa in names
              if isa != base]
    return 1 if any(differ) else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    save = sub.add_parser("save", help="filter with the installed build and save every output")
    save.add_argument("out")
    forced = sub.add_parser("isas", help="save under every ISA this CPU runs and compare each to baseline's")
    forced.add_argument("--against", metavar="REV", help="compare each to the build of commit REV instead")
    forced.add_argument("--keep", metavar="DIR", help="keep the saved files in DIR (default: a temporary folder)")
    for p in (save, forced):
        p.add_argument("--size", type=int, default=96, help="texture size in texels (default 96)")
        p.add_argument("--footprints", type=int, default=2000, help="footprints per random set (default 2000)")
        p.add_argument("--sets", default="", help="comma-separated standard sets (default: all)")
    cmp = sub.add_parser("compare", help="compare two saved files to the bit")
    cmp.add_argument("a")
    cmp.add_argument("b")
    args = parser.parse_args(argv)

    if args.command == "save":
        out = outputs(args.size, args.footprints, [name for name in args.sets.split(",") if name])
        np.savez_compressed(args.out, **out)
        print(f"{len(out)} arrays saved to {args.out}")
        return 0
    if args.command == "isas":
        save_args = ["--size", str(args.size), "--footprints", str(args.footprints), "--sets", args.sets]
        if args.keep:
            Path(args.keep).mkdir(parents=True, exist_ok=True)
            return isas(save_args, Path(args.keep), args.against)
        with tempfile.TemporaryDirectory(prefix="ffmip-isas-") as folder:
            return isas(save_args, Path(folder), args.against)
    return 1 if print_differences(load(args.a), load(args.b)) else 0


if __name__ == "__main__":
    sys.exit(main())
