"""The report's page: ``index.md`` and ``index.html`` (the same content)
from a list of Sections, and each section's numbers as ``data/<slug>.json``.

Every file is written whole and atomically (``ffmip.io.atomic_write``), so a
reader never sees half a page; the folder is regenerated, never edited.
"""

from __future__ import annotations

import html
import json
import math
import re
from pathlib import Path

from .. import io
from .context import Section

STYLE = """body{font-family:system-ui,sans-serif;max-width:72rem;margin:2rem auto;padding:0 1rem;line-height:1.45}
table{border-collapse:collapse;font-size:.85rem;margin:.5rem 0}td,th{border:1px solid #ccc;padding:.2rem .4rem}
th{background:#f2f2f2}img{max-width:100%}code{background:#f4f4f4;padding:0 .2rem}"""


def jsonable(value):
    """``value`` with NaN and infinities as None and tuples as lists, so
    ``json.dumps(..., allow_nan=False)`` takes it (strict JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return jsonable(value.item())
    return value


def anchor(title: str) -> str:
    """A heading's anchor as GitHub makes it (lower case, punctuation
    dropped, spaces to '-'); index.html's headings get the same ids."""
    return re.sub(r"[^\w\- ]", "", title.lower()).replace(" ", "-")


def markdown(title: str, preamble: str, sections: list[Section]) -> str:
    """index.md's text: the title, the preamble, a contents list, then each
    section as a level-2 heading and its body."""
    lines = [f"# {title}", "", preamble, "", "Contents: " + " · ".join(
        f"[{s.title}](#{anchor(s.title)})" for s in sections), ""]
    for s in sections:
        lines += [f"## {s.title}", "", s.markdown.rstrip(), ""]
    return "\n".join(lines)


def to_html(title: str, text: str) -> str:
    """index.html from index.md's text (the ``markdown`` package, tables on;
    headings get :func:`anchor` ids, as the contents links)."""
    import markdown as md

    body = md.markdown(text, extensions=["tables", "toc"],
                       extension_configs={"toc": {"slugify": lambda value, separator: anchor(value)}})
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style></head><body>\n{body}\n</body></html>\n")


def write(out: Path, title: str, preamble: str, sections: list[Section], meta: dict) -> list[Path]:
    """Writes index.md, index.html, data/<section slug>.json and
    data/report.json (``meta``: how the report was made) under ``out``;
    returns the paths written."""
    out = Path(out)
    (out / "data").mkdir(parents=True, exist_ok=True)
    slugs = [s.slug for s in sections]
    if len(set(slugs)) != len(slugs):
        raise ValueError(f"section titles must differ as slugs, got {slugs}")
    text = markdown(title, preamble, sections)
    written = [io.atomic_write(out / "index.md", text.encode()),
               io.atomic_write(out / "index.html", to_html(title, text).encode())]
    for s in sections:
        blob = json.dumps(jsonable(s.data), indent=1, allow_nan=False, sort_keys=False)
        written.append(io.atomic_write(out / "data" / f"{s.slug}.json", blob.encode()))
    blob = json.dumps(jsonable(dict(meta, sections=[{"title": s.title, "data": f"data/{s.slug}.json"}
                                                    for s in sections])), indent=1, allow_nan=False)
    written.append(io.atomic_write(out / "data" / "report.json", blob.encode()))
    return written
