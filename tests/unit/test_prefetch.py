"""Texel prefetches: every block Plans' prefetch() compiles to prefetch
instructions, and no prefetch policy changes a result.

GCC counts __builtin_prefetch as free of side effects: a function whose only
effect was prefetches was found const and every call to it deleted, which left
no texel prefetch in the binary (docs/decisions.md, "Texel prefetches").
The first test compiles each Plans' prefetch(), with the kernels' flags and
copies, into an assembly listing and counts the prefetch instructions of each
function.
"""

from __future__ import annotations

import platform
import re
import shutil
import subprocess

import numpy as np
import pytest

import ffmip
from conftest import REPO, unavailable
from ffmip import synthetic

SOURCE = r"""
#include "ffm_internal.h"
#include "sampling.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS {
// extern "C" names, so that the listing names each function plainly.
extern "C" {
void ask_bilinear(const BilinearPlans<8>& p, const MipMap& mip, int k) { p.prefetch(mip, k); }
void ask_trilinear(const TrilinearPlans<8>& p, const MipMap& mip, int k) { p.prefetch(mip, k); }
void ask_ffm(const FFMFilter::Plans<8>& p, const FFMFilter& f, int k) { p.prefetch(f, k); }
void ask_ffm_adaptive(const FFMFilter::AdaptivePlans<8>& p, const FFMFilter& f, int k) { p.prefetch(f, k); }
}
}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
"""

FUNCTIONS = ("ask_bilinear", "ask_trilinear", "ask_ffm", "ask_ffm_adaptive")
# The kernel copies as CMakeLists.txt compiles them (x86-64; isa.h).
COPIES = {
    "baseline": ["-DFFMIP_ISA_BASELINE", "-DFFMIP_ISA_NS=baseline"],
    "avx2": ["-DFFMIP_HAVE_AVX2", "-DFFMIP_ISA_AVX2", "-DFFMIP_ISA_NS=avx2"],
}


def prefetches(listing: str) -> dict[str, int]:
    """Prefetch instructions in each of FUNCTIONS' bodies in an x86 listing."""
    counts, current = {}, None
    for line in listing.splitlines():
        label = re.match(r"^([A-Za-z_][\w.]*):", line)
        if label:
            current = label.group(1) if label.group(1) in FUNCTIONS else None
            if current:
                counts[current] = 0
        elif current and re.match(r"\s+prefetch", line):
            counts[current] += 1
    return counts


@pytest.mark.parametrize("copy", sorted(COPIES))
def test_every_plans_prefetch_asks_for_texels(tmp_path, copy):
    if platform.machine().lower() not in ("x86_64", "amd64"):
        pytest.skip("reads an x86-64 listing")
    cxx = shutil.which("c++") or shutil.which("g++")
    if not cxx:
        unavailable("needs a C++ compiler (c++ or g++)")
    src = tmp_path / "ask.cpp"
    src.write_text(SOURCE)
    flags = ["-std=gnu++17", "-O3", "-ffp-contract=off", "-fno-trapping-math", "-march=x86-64-v2",
             f"-I{REPO / 'addon' / 'native'}", *COPIES[copy], "-S", "-o", "-", str(src)]
    build = subprocess.run([cxx, *flags], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-4000:]
    counts = prefetches(build.stdout)
    assert set(counts) == set(FUNCTIONS), f"functions not found in the listing: {set(FUNCTIONS) - set(counts)}"
    assert all(n >= 2 for n in counts.values()), counts


@pytest.fixture
def policy():
    """Sets the native prefetch policy for a test, and restores it after."""
    before = ffmip._native.prefetch_policy()
    yield ffmip._native.set_prefetch_policy
    ffmip._native.set_prefetch_policy(before)


def test_no_prefetch_policy_changes_a_result(policy):
    # The standard sets in their order and shuffled (scattered blocks), on a
    # texture whose levels 0..4 are large enough to be asked for.
    mip = ffmip.MipMap(synthetic.value_noise(256))
    sets = synthetic.standard_sets(256, n=2000)
    rng = np.random.default_rng(3)
    batches = [q for q in sets.values()] + [q[rng.permutation(len(q))] for q in sets.values()]
    quads = np.concatenate(batches)
    assert policy("scattered") == "scattered"
    for mode in ("bilinear", "trilinear", "ffm", "ffm_adaptive"):
        results = {}
        for name in ("never", "always", "scattered"):
            policy(name)
            r = ffmip.filter(mip, quads, mode, threads=2)
            results[name] = (r.colors, r.level, r.texels, r.path)
        for name in ("always", "scattered"):
            assert all(np.array_equal(a, b) for a, b in zip(results["never"], results[name])), (mode, name)


def test_prefetch_policy_names_are_checked(policy):
    with pytest.raises(ValueError, match="prefetch policy must be one of scattered, always, never"):
        policy("sometimes")
    assert ffmip._native.prefetch_policy() == "scattered"
