"""wrap_index (addon/native/mipmap.h) maps every int index as the division it
replaced did: a small C++ program built from the header compares it, under
every wrap, with i % n taken the old way, on the edges of each period
(negative, multiples of n, one period either side, INT_MIN and INT_MAX) and
across three periods either side of small textures."""

from __future__ import annotations

import shutil
import subprocess

from conftest import REPO, unavailable

PROGRAM = r"""
#include <climits>
#include <cstdio>
#include <vector>
#include "mipmap.h"

using ffmip::Wrap;

// The rule as it was, with a division for every index outside [0, n).
static bool by_division(int& i, int n, Wrap wrap) {
    if (static_cast<unsigned>(i) < static_cast<unsigned>(n)) return true;
    switch (wrap) {
        case Wrap::Repeat: i %= n; if (i < 0) i += n; return true;
        case Wrap::Clamp: i = i < 0 ? 0 : n - 1; return true;
        case Wrap::Black: return false;
        case Wrap::Mirror: {
            const int period = 2 * n;
            i %= period; if (i < 0) i += period;
            if (i >= n) i = period - 1 - i;
            return true;
        }
    }
    return false;
}

int main() {
    const int sizes[] = {1, 2, 3, 7, 64, 1000, 1024, 1 << 20, (1 << 30) - 1};
    const Wrap wraps[] = {Wrap::Repeat, Wrap::Clamp, Wrap::Black, Wrap::Mirror};
    long checked = 0, wrong = 0;
    for (int n : sizes) {
        std::vector<long long> is = {INT_MIN, INT_MIN + 1, INT_MAX, INT_MAX - 1};
        for (long long k = -4; k <= 4; ++k)
            for (long long d = -1; d <= 1; ++d) is.push_back(k * n + d);
        if (n <= 1024)
            for (long long i = -3LL * 2 * n - 2; i <= 3LL * 2 * n + 2; ++i) is.push_back(i);
        for (long long i64 : is) {
            if (i64 < INT_MIN || i64 > INT_MAX) continue;
            for (Wrap w : wraps) {
                int a = static_cast<int>(i64), b = a;
                const bool in_a = ffmip::wrap_index(a, n, w), in_b = by_division(b, n, w);
                ++checked;
                if (in_a != in_b || (in_a && a != b)) {
                    if (++wrong < 10) std::printf("n=%d i=%lld wrap=%d: %d,%d against %d,%d\n", n, i64, int(w), in_a, a, in_b, b);
                }
            }
        }
    }
    std::printf("checked %ld wrong %ld\n", checked, wrong);
    return wrong != 0;
}
"""


def test_wrap_index_matches_the_division_on_every_edge(tmp_path):
    cxx = shutil.which("c++") or shutil.which("g++")
    if not cxx:
        unavailable("needs a C++ compiler (c++ or g++)")
    src, exe = tmp_path / "wrap_index.cpp", tmp_path / "wrap_index"
    src.write_text(PROGRAM)
    build = subprocess.run([cxx, "-std=c++17", "-O2", f"-I{REPO / 'addon' / 'native'}", str(src), "-o", str(exe)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-4000:]
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-4000:]
    assert "wrong 0" in run.stdout
