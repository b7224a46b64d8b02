"""``python -m ffmip report --quick`` on one small Blender scene and one
synthetic set: the files it writes, its links, and that its numbers agree
with each other (the reference's own error is 0, each Pareto front is
non-dominated and holds the fastest and the most accurate point, every
target has a status)."""

import json
import math
import re
from pathlib import Path

import pytest

from conftest import require

require("bpy")
require("matplotlib")
require("flip_evaluator")
require("markdown")

from ffmip import report  # noqa: E402
from ffmip.report import speed_error, targets  # noqa: E402

SCENES = ["checkerboard", "synthetic:aniso_16"]


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("report")
    index = report.run(folder, quick=True, scenes=SCENES)
    assert index == folder / "index.md"
    return folder


def _data(out: Path, name: str) -> dict:
    return json.loads((out / "data" / f"{name}.json").read_text())


def test_files_and_links(out):
    md = (out / "index.md").read_text()
    html = (out / "index.html").read_text()
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert images and set(images) == set(re.findall(r'<img[^>]* src="([^"]+)"', html))
    for link in images:
        path = out / link
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", link
        assert path.stat().st_size < 200_000, f"{link} is {path.stat().st_size} bytes"
    assert set(images) == {f"figures/{p.name}" for p in (out / "figures").iterdir()}
    anchors = re.findall(r"\]\(#([^)]+)\)", md)
    assert "targets-and-the-papers-claims" in anchors  # GitHub's anchor of the heading
    for a in anchors:
        assert f'id="{a}"' in html, a
    meta = _data(out, "report")
    for s in meta["sections"]:
        assert (out / s["data"]).is_file(), s
        assert f"## {s['title']}" in md
    assert md.index("## Summary") < md.index("## Targets") < md.index("## Speed against error")
    assert meta["scenes"] == ["checkerboard", "synthetic:aniso_16:checkerboard"]


def test_reference_error_is_zero_and_errors_agree(out):
    table = _data(out, "measurements")["measurements"]
    assert set(table) == set(_data(out, "report")["scenes"])
    for key, modes in table.items():
        ref = modes["reference"]
        for part in ("all", "minified", "magnified"):
            assert ref[part]["rmse"] in (0, None) and ref[part]["psnr"] is None, (key, part)
        assert ref["all"]["pixels"] == ref["minified"]["pixels"] + ref["magnified"]["pixels"] > 0
        for label, m in modes.items():
            if label == "reference":
                continue
            e = m["all"]
            assert e["rmse"] > 0 and e["psnr"] == pytest.approx(-20 * math.log10(e["rmse"]))
            assert e["max_error"] >= e["rmse"]
            assert m["ns_1"] > 0
            if m["family"] == "ffmip":  # peers time one thread only, or whole renders, and count no texels
                assert m["ns_all"] > 0 and m["texels_per_pixel"] >= 1
            else:
                assert m["texels_per_pixel"] is None and m["notes"]
        image = not key.startswith("synthetic:")
        assert (ref["flip"] == 0 and ref["sharpness"] == 1) if image else ref["flip"] is None
    bake = _data(out, "measurements")["bake_seconds"]
    assert set(bake) == {m.label for m in report.measure.modes(True)} and all(s > 0 for s in bake.values())


def test_pareto_front_is_non_dominated_and_has_both_ends(out):
    data = _data(out, "speed-against-error")
    for key, front in data["pareto"].items():
        pts = {k: (v["ns_per_pixel"], v["rmse"]) for k, v in data["points"][key].items()}
        assert "reference" not in pts
        for k in front:
            assert not any(q[0] <= pts[k][0] and q[1] <= pts[k][1] and q != pts[k] for q in pts.values()), k
        for k in set(pts) - set(front):
            assert any(q[0] <= pts[k][0] and q[1] <= pts[k][1] and q != pts[k] for q in pts.values()), k
        assert min(pts, key=lambda k: pts[k][0]) in front
        assert min(pts, key=lambda k: pts[k][1]) in front


def test_pareto_function():
    pts = {"a": (1.0, 5.0), "b": (2.0, 4.0), "c": (2.0, 6.0), "d": (3.0, 4.0), "e": (4.0, 1.0), "f": (4.0, 1.0)}
    assert speed_error.pareto(pts) == ["a", "b", "e", "f"]


def test_every_target_has_a_status(out):
    data = _data(out, "targets-and-the-paper-s-claims")
    rows = data["targets"]
    assert {r["status"] for r in rows} <= {targets.MET, targets.MISSED, targets.UNMEASURED}
    by_id = {r["id"]: r for r in rows}
    for claim in targets.CLAIMS:  # the paper's claims are measured on every run
        assert by_id[claim]["status"] in (targets.MET, targets.MISSED), by_id[claim]
        assert set(by_id[claim]["per_scene"]) == set(_data(out, "report")["scenes"])
    for r in rows:
        if r["status"] == targets.MISSED:
            assert r["by_how_much"] and r["value"] is not None, r
        if r["status"] == targets.UNMEASURED:
            assert r["why"], r
        if r["source"] == "issue":  # the targets say what would meet them where missed
            assert bool(r["close"]) == (r["status"] == targets.MISSED), r
    # both peers ran (./run test installs OpenImageIO's library), so the Pareto target is measured
    families = {m["family"] for modes in _data(out, "measurements")["measurements"].values() for m in modes.values()}
    assert families == {"ffmip", "oiio", "cycles"}
    assert by_id["issue_pareto_ffmip"]["status"] in (targets.MET, targets.MISSED)
    assert sum(data["counts"].values()) == len(rows) == sum(_data(out, "summary")["targets"].values())


def test_unknown_scene_is_a_clear_error(tmp_path, capsys):
    from ffmip.__main__ import main
    from ffmip.blender import cli

    args = ["--quick", "--scenes", "nowhere", "--out", str(tmp_path)]
    for command in (report.main, lambda a: main(["report", *a]), lambda a: cli.main(["report", *a])):
        assert command(args) == 2
        assert "unknown scene nowhere; the scenes are checkerboard" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
