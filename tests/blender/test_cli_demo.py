"""The demo as a newcomer's first command: its table times warm runs, and
every share it prints is explained."""

from __future__ import annotations

from conftest import require

bpy = require("bpy")

from ffmip import api  # noqa: E402
from ffmip.__main__ import main  # noqa: E402


def test_the_demo_warms_every_mode_up_before_timing_it(scenes, tmp_path, capsys, monkeypatch):
    calls = []
    real = api.filter

    def recording(mip, quads, options, **fields):
        calls.append((options.mode, len(quads)))
        return real(mip, quads, options, **fields)

    monkeypatch.setattr(api, "filter", recording)
    assert main(["demo", "--out", str(tmp_path), "--size", "40", "--checker-size", "64", "--modes",
                 "nearest,ffm_adaptive", "--quiet"]) == 0
    modes = ["nearest", "ffm_adaptive", "reference"]
    assert [m for m, _ in calls] == modes + modes  # a warm-up call per mode, then the timed frame
    for (_, warm), (_, timed) in zip(calls[:3], calls[3:]):
        assert 0 < warm < timed
    text = capsys.readouterr().out
    lines = text.splitlines()
    k = next(i for i, l in enumerate(lines) if l.startswith("ffm_adaptive paths over"))
    assert " other " in lines[k] and lines[k + 1].startswith("(other: footprints sent to FFM that its window tables")
