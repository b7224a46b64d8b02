"""Writes that fail (a full disk, a file where a folder should be) raise
ffmip.io.ImageFileError naming the file and why, and leave no temporary
and no truncated file behind."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from ffmip import io

# A child process with a file size limit: a write past it fails with EFBIG
# (Python ignores SIGXFSZ), as a full disk fails with ENOSPC.
LIMITED_WRITER = textwrap.dedent("""
    import resource, sys
    from pathlib import Path
    import numpy as np
    from ffmip import io
    resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))
    out = Path(sys.argv[1])
    io.write_exr(out / "small.exr", np.zeros((4, 4, 4), np.float32))
    big = np.random.default_rng(0).random((256, 256, 4)).astype(np.float32)
    writes = {"big.exr": lambda p: io.write_exr(p, big), "big.png": lambda p: io.write_png(p, big),
              "big.gif": lambda p: io.write_gif(p, [big, big[::-1]], 2.0),
              "big.json": lambda p: io.atomic_write(p, b"x" * 100000)}
    for name, write in writes.items():
        try:
            write(out / name)
            print(name, "written")
        except io.ImageFileError as e:
            print(name, "ImageFileError", e)
""")


def test_a_write_past_the_disk_space_fails_and_leaves_no_file(tmp_path):
    run = subprocess.run([sys.executable, "-c", LIMITED_WRITER, str(tmp_path)], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    lines = dict(line.split(" ", 1) for line in run.stdout.splitlines())
    for name in ("big.exr", "big.png", "big.json"):
        assert lines[name].startswith(f"ImageFileError cannot write '{tmp_path / name}': "), lines[name]
    assert "File too large" in lines["big.json"]
    # A GIF writer may be missing (OpenImageIO 3.0's wheels); where there is one, it fails too.
    assert lines["big.gif"].startswith("ImageFileError"), lines["big.gif"]
    # The PNG writer reported success before the check of its close: no truncated PNG was renamed into place.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.exr"]


def test_a_file_where_a_folder_should_be(tmp_path):
    (tmp_path / "file").write_bytes(b"")
    with pytest.raises(io.ImageFileError, match=r"cannot write '.*file/sub/x.exr': '.*file' is a file, not a folder"):
        io.write_exr(tmp_path / "file" / "sub" / "x.exr", np.ones((2, 2, 4), np.float32))
    with pytest.raises(io.ImageFileError, match=r"cannot write '.*file/x.json': '.*file' is a file, not a folder"):
        io.atomic_write(tmp_path / "file" / "x.json", b"{}")
    (tmp_path / "dir.json").mkdir()
    with pytest.raises(io.ImageFileError, match=r"cannot write '.*dir.json': Is a directory"):
        io.atomic_write(tmp_path / "dir.json", b"{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir.json", "file"]
    assert not list((tmp_path / "dir.json").iterdir())


def test_temporary_names_are_recognised(tmp_path):
    seen = []
    io.files._replace_atomically(tmp_path / "frame_0001.exr", lambda tmp: seen.append(tmp.name))
    assert io.files.temporary_target(seen[0]) == "frame_0001.exr"
    assert io.files.temporary_target("frame_0001.exr") is None
    assert io.files.temporary_target(".frame_0001.exr.tmp") is None
