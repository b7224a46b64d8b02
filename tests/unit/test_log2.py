"""The polynomial of log2_fast (addon/native/log2.h), trilinear's level.

Its coefficients come from fit() below; `python tests/unit/test_log2.py`
prints them in the header's layout. The tests hold the header to the fit and
to the error bound it documents.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from numpy.polynomial import chebyshev

HEADER = Path(__file__).resolve().parents[2] / "addon" / "native" / "log2.h"
# t = m - 1 for the mantissa m in [sqrt(1/2), sqrt(2)).
LO, HI = np.sqrt(0.5) - 1, np.sqrt(2) - 1


def fit(degree: int = 11, nodes: int = 6000) -> np.ndarray:
    """P's coefficients, lowest first, for log2(1 + t) ~ t P(t) on [LO, HI]:
    least squares on Chebyshev nodes of the interval (close to minimax)."""
    t = np.cos(np.pi * (np.arange(nodes) + 0.5) / nodes) * (HI - LO) / 2 + (HI + LO) / 2
    return chebyshev.cheb2poly(chebyshev.chebfit(t, np.log1p(t) / (np.log(2) * t), degree))


def header_coefficients() -> np.ndarray:
    body = re.search(r"constexpr double c\[12\] = \{([^}]*)\}", HEADER.read_text()).group(1)
    return np.array([float(v) for v in body.split(",")])


def log2_1p(t: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The header's evaluation, operation for operation (float64, no fused multiply-add)."""
    t2 = t * t
    t4 = t2 * t2
    t8 = t4 * t4
    p03 = (c[0] + c[1] * t) + (c[2] + c[3] * t) * t2
    p47 = (c[4] + c[5] * t) + (c[6] + c[7] * t) * t2
    p811 = (c[8] + c[9] * t) + (c[10] + c[11] * t) * t2
    return t * ((p03 + p47 * t4) + p811 * t8)


def test_header_holds_the_fit():
    np.testing.assert_allclose(header_coefficients(), fit(), rtol=1e-6)


def test_error_bound_on_the_mantissa_range():
    """log2.h documents 1e-10 of std::log2; the polynomial keeps well inside it."""
    t = np.linspace(LO, HI, 400_001)
    err = np.abs(log2_1p(t, header_coefficients()) - np.log2(1 + t))
    assert err.max() < 1e-10
    assert log2_1p(np.zeros(1), header_coefficients())[0] == 0.0  # exact at powers of two


if __name__ == "__main__":
    print(", ".join(repr(float(v)) for v in fit()))
