"""The weighting tables seen from Python: their sizes (Table 1, counted from
the structures really built), content checksums, and the report generator
behind ``tables/``.

``python -m ffmip tables`` rewrites ``tables/TABLE1.md`` and
``tables/checksums.json``; ``python -m ffmip tables --check`` fails when they
are stale. ``tables/configurations.json`` lists the shipped configurations and
is checked against what the native core builds.
"""

from __future__ import annotations

import functools
import hashlib
import json
from math import comb
from pathlib import Path

import numpy as np

from . import _native
from .cache import choose_default_directory
from .errors import OptionValueError
from .options import TABLE_M, FilterOptions, check_choice

SNAPPINGS = dict(_native.Snapping.__members__)

# The paper's Table 1, keyed by (M, snapping, a, b) with a <= b: (weights, pointers).
PAPER_TABLE1 = {
    (8, "midpoint", 2, 4): (2_688, 400),
    (8, "integer", 2, 4): (13_728, 2_955),
    (16, "midpoint", 4, 4): (29_568, 3_136),
    (16, "midpoint", 2, 8): (53_760, 3_136),
    (16, "integer", 4, 4): (48_576, 14_425),
    (16, "integer", 2, 8): (139_840, 18_279),
    (32, "midpoint", 2, 16): (952_320, 30_784),
    (32, "midpoint", 4, 8): (364_800, 30_784),
    (32, "integer", 2, 16): (1_975_680, 127_551),
    (32, "integer", 4, 8): (865_536, 87_165),
    (64, "midpoint", 8, 8): (2_999_808, 254_080),
    (64, "integer", 8, 8): (5_015_552, 518_481),
}


def configurations() -> list[tuple[int, str, int, int]]:
    """Every table the core can build: (M, snapping, a, b), a x b texels along u, v."""
    return [
        (M, snap, a, b)
        for M in TABLE_M
        for snap in SNAPPINGS
        for a, b in _native.window_shapes(M)
    ]


def _grid(snapping: str, a: int, b: int) -> tuple[int, int]:
    return (a, b) if snapping == "midpoint" else (a + 1, b + 1)


@functools.lru_cache(maxsize=None)
def _row(M: int, snapping: str, a: int, b: int) -> dict:
    gw, gh = _grid(snapping, a, b)
    n = gw * gh
    border = 2 * (gw + gh) - 4
    built = _native.paper_structure(M, SNAPPINGS[snapping], a, b)
    paper = PAPER_TABLE1.get((M, snapping, min(a, b), max(a, b)), (None, None))
    return {
        "M": M,
        "snapping": snapping,
        "shape": (a, b),
        "grid": (gw, gh),
        "positions": n,
        "border": border,
        "weights": built["weights"],
        "pointers": built["pointers"],
        "paper_weights": paper[0],
        "paper_pointers": paper[1],
        "formula_weights": border * (border - 1) * (n - 2) * M,
        "formula_pointers": n + n * (n - 1) + n * (n - 1) * (n - 2),
        "complete_weights": comb(n, 3) * M,
    }


def table_sizes() -> list[dict]:
    """One dict per table: ``M``, ``snapping``, ``shape`` (a, b) texels,
    ``grid`` (snap positions along u, v), ``positions`` n, ``border`` B,
    ``weights`` and ``pointers`` counted from the paper's structure as built
    (W sized by its border premise, three pointer stages), ``paper_weights``
    and ``paper_pointers`` as Table 1 prints them (None for shapes it does not
    list; a x b and b x a are the same table there), ``formula_weights`` /
    ``formula_pointers`` (B(B-1)(n-2)M and n + n(n-1) + n(n-1)(n-2)), and
    ``complete_weights``: C(n, 3) M, the sorted-triple table filtering uses."""
    return [dict(_row(*c)) for c in configurations()]


def table_weights(M: int, snapping: str, a: int, b: int, precision: str = "float") -> np.ndarray:
    """The complete table: (C(n, 3), M) coverage of each sorted position
    triple over the window's texels (x + y a), float32 fractions of a texel
    or the paper's uint8 0..255. ``precision``: "float" or "byte".

    Raises:
        OptionTypeError / OptionValueError: M or snapping is not a table's,
        (a, b) not one of ``_native.window_shapes(M)``, or precision unknown.
    """
    opt = FilterOptions(M=M, snapping=snapping)
    check_choice("precision", precision, ("float", "byte"))
    if (a, b) not in [tuple(s) for s in _native.window_shapes(opt.M)]:
        shapes = ", ".join(f"{w}x{h}" for w, h in _native.window_shapes(opt.M))
        raise OptionValueError(f"a x b must be a window shape of M = {opt.M} ({shapes}), got {a}x{b}")
    choose_default_directory()
    return _native.table_weights(opt.M, SNAPPINGS[opt.snapping], a, b, precision == "byte")


def checksums() -> dict:
    """sha256 of every table's byte and float weights (freshly built)."""
    out = {}
    for M, snap, a, b in configurations():
        key = f"M{M}-{snap}-{a}x{b}"
        out[key] = {
            prec: hashlib.sha256(
                np.ascontiguousarray(_native.table_weights(M, SNAPPINGS[snap], a, b, prec == "byte", False)).tobytes()
            ).hexdigest()
            for prec in ("byte", "float")
        }
    return out


def premise_misses() -> list[dict]:
    """How often the paper's border-premise structure misses a triangle on the
    standard grazing-plane footprints (1024 x 1024 texture), per M and
    snapping: the fraction of table-filtered pixels whose lookup would fail."""
    from .api import MipMap, paper_premise
    from .synthetic import plane_view

    quads, mask = plane_view()
    mip = MipMap(np.zeros((1024, 1024, 1), np.float32))
    rows = []
    for M in (8, 16, 32, 64):
        for snap in SNAPPINGS:
            r = paper_premise(mip, quads[mask], M, snap)
            looked_up = int((r != 2).sum())
            rows.append({"M": M, "snapping": snap, "pixels": looked_up, "missed": int((r == 1).sum())})
    return rows


def _fmt(v) -> str:
    return "—" if v is None else f"{v:,}"


def report() -> str:
    """The Markdown text of ``tables/TABLE1.md``."""
    lines = [
        "# Table 1, counted from the built structures",
        "",
        "Generated by `python -m ffmip tables`; do not edit. `W` and `pointers` count the",
        "paper's structure as the generator builds it (W sized by the border premise: two",
        "corners of every triangle on the window's border; three pointer stages). The",
        "paper's figures stand beside them; NOTES.md explains those that differ (the",
        "pointers of MS 4x4 and MS 2x8, the weights of I 5x5, I 3x9 and I 5x9). `complete` is the",
        "sorted-triple table that filtering uses: C(n, 3) M weights, every triangle.",
        "",
        "| M | kind | texels | grid | n | B | W built | W paper | pointers built | pointers paper | complete |",
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in table_sizes():
        a, b = r["shape"]
        gw, gh = r["grid"]
        kind = "MS" if r["snapping"] == "midpoint" else "I"
        lines.append(
            f"| {r['M']} | {kind} | {a}x{b} | {gw}x{gh} | {r['positions']} | {r['border']} | {_fmt(r['weights'])} "
            f"| {_fmt(r['paper_weights'])} | {_fmt(r['pointers'])} | {_fmt(r['paper_pointers'])} "
            f"| {_fmt(r['complete_weights'])} |"
        )
    lines += [
        "",
        "## Footprints the paper's structure misses",
        "",
        "The 600 x 600 grazing-plane view (`ffmip.synthetic.plane_view`, 1024 x 1024 texture):",
        "pixels filtered through a table, and those for which one of FFM's two triangles has",
        "fewer than two corners on the window's border, so the paper's W has no entry.",
        "",
        "| M | kind | pixels | missed | share |",
        "|---|---|---:|---:|---:|",
    ]
    for r in premise_misses():
        kind = "MS" if r["snapping"] == "midpoint" else "I"
        share = r["missed"] / r["pixels"] if r["pixels"] else 0.0
        lines.append(f"| {r['M']} | {kind} | {r['pixels']:,} | {r['missed']:,} | {share:.1%} |")
    return "\n".join(lines) + "\n"


def generate() -> dict[str, str]:
    """The generated files' texts, by file name (relative to ``tables/``)."""
    return {
        "TABLE1.md": report(),
        "checksums.json": json.dumps(checksums(), indent=2, sort_keys=True) + "\n",
    }


def write(out_dir: Path, check: bool = False) -> list[str]:
    """Writes the generated files into ``out_dir`` (or, with ``check``, only
    compares); returns the names that were (or would be) changed."""
    stale = []
    for name, text in generate().items():
        path = Path(out_dir) / name
        if not path.exists() or path.read_text() != text:
            stale.append(name)
            if not check:
                path.write_text(text)
    return stale


def add_command(subparsers) -> None:
    """Registers ``python -m ffmip tables [--out DIR] [--check]``."""
    p = subparsers.add_parser("tables", help="regenerate tables/TABLE1.md and tables/checksums.json")
    p.add_argument("--out", default="tables", help="the repository's tables/ folder (default: ./tables)")
    p.add_argument("--check", action="store_true", help="only report stale files; exit 1 if any")
    p.set_defaults(func=_run_command)


def _run_command(args) -> int:
    stale = write(Path(args.out), check=args.check)
    for name in stale:
        print(f"{'stale' if args.check else 'wrote'}: {Path(args.out) / name}")
    return 1 if (args.check and stale) else 0
