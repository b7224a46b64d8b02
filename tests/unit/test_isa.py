"""Run-time choice of the kernel copy (addon/native/isa.h): ffmip.isa() says
which runs, FFMIP_ISA forces one at import with a clear error where it cannot
run, and every copy this CPU runs filters every mode to the bits of the
baseline copy."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import ffmip

KNOWN = ("baseline", "avx2", "avx512")

# Every mode with the option sets that take code paths of their own, on a
# texture whose odd sizes and wrap modes reach the edge and seam code, over
# footprints from sub-texel to large, crossing and degenerate: the digest of
# every output array.
DIGEST = """
import hashlib, sys
import numpy as np
import ffmip
sys.path.insert(0, {tests!r})
from helpers import mixed_quads, mode_options, random_texture
h = hashlib.sha256()
quads = mixed_quads(900, 37, 23, seed=5)
quads[::50] = quads[::50, :1]  # points
quads[1::50, 2:] = quads[1::50, 1::-1]  # segments
for wrap in ("repeat", "mirror", "clamp", "black"):
    mip = ffmip.MipMap(random_texture(23, 37, 3, seed=2), wrap=wrap)
    for mode in ffmip.MODES:
        for opts in mode_options(mode) + ([dict(weights="float"), dict(collapsed="box")] if mode == "ffm" else []):
            r = ffmip.filter(mip, quads, mode, threads=2, **opts)
            for a in (r.colors, r.level, r.texels, r.path):
                h.update(np.ascontiguousarray(a).tobytes())
print(ffmip.isa(), h.hexdigest())
"""


def _python(code: str, isa: str | None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("FFMIP_ISA", None)
    if isa is not None:
        env["FFMIP_ISA"] = isa
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)


def test_isa_is_one_the_cpu_runs():
    supported = ffmip.supported_isas()
    assert supported[0] == "baseline"
    assert set(supported) <= set(KNOWN)
    assert ffmip.isa() in supported
    if not os.environ.get("FFMIP_ISA"):
        assert ffmip.isa() == supported[-1]  # the widest, unforced


@pytest.mark.parametrize("isa", KNOWN)
def test_forcing_an_isa(isa):
    r = _python("import ffmip; print(ffmip.isa())", isa)
    if isa in ffmip.supported_isas():
        assert r.returncode == 0, r.stderr
        assert r.stdout.strip() == isa
    else:
        assert r.returncode != 0
        assert f"FFMIP_ISA={isa}: this CPU or build cannot run it" in r.stderr


def test_an_unknown_isa_fails_the_import_by_name():
    r = _python("import ffmip", "sse9")
    assert r.returncode != 0
    assert "ImportError" in r.stderr and "FFMIP_ISA=sse9 names no instruction set" in r.stderr


def test_every_copy_gives_the_baselines_bits():
    tests = os.path.dirname(os.path.abspath(__file__))
    digests = {}
    for isa in ffmip.supported_isas():
        r = _python(DIGEST.format(tests=tests), isa)
        assert r.returncode == 0, r.stderr
        ran, digest = r.stdout.split()
        assert ran == isa
        digests[isa] = digest
    assert len(set(digests.values())) == 1, digests

