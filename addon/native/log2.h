// Base-2 logarithms for the per-pixel level choice, read off the bits of a
// double: no libm call on the hot path, exact at powers of two.
#pragma once

#include <cstdint>
#include <cstring>

namespace ffmip {

// floor(log2 x) and ceil(log2 x) for finite, normal x > 0.
inline int floor_log2(double x) {
    uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    return static_cast<int>((bits >> 52) & 0x7ff) - 1023;
}

inline int ceil_log2(double x) {
    uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    const int e = static_cast<int>((bits >> 52) & 0x7ff) - 1023;
    return (bits & ((uint64_t(1) << 52) - 1)) ? e + 1 : e;
}

// log2 x for finite, normal x > 0, within 1e-10 of std::log2 (a MIP level's
// fraction only blends two levels, so this is far below anything visible).
// x = 2^e m with m in [sqrt(1/2), sqrt(2)), and log2 m = t P(t) with t = m - 1
// by a polynomial P of degree 11 (tests/unit/test_log2.py fits it, prints
// the coefficients and checks the bound). Exact at powers of two, where t = 0.
inline double log2_fast(double x) {
    uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    // Rebias so that the mantissa lands in [sqrt(1/2), sqrt(2)): subtracting the
    // bits of sqrt(1/2) moves the exponent step to that point.
    constexpr uint64_t kSqrtHalfBits = 0x3fe6a09e667f3bcdULL;
    const uint64_t shifted = bits - kSqrtHalfBits;
    const int e = static_cast<int>(static_cast<int64_t>(shifted) >> 52);
    const uint64_t m_bits = bits - (static_cast<uint64_t>(static_cast<int64_t>(e)) << 52);
    double m;
    std::memcpy(&m, &m_bits, sizeof m);
    // t = m - 1 is exact. P in pairs of terms (Estrin's scheme): no division
    // and a chain four multiply-adds deep, because the level this feeds is
    // what every texel address of trilinear waits on (the series of atanh in
    // s = (m - 1) / (m + 1) needs a division first).
    const double t = m - 1.0, t2 = t * t, t4 = t2 * t2, t8 = t4 * t4;
    constexpr double c[12] = {1.4426950409375956, -0.7213475252297142, 0.48089832160240414, -0.3606727982121336,
                              0.2885405721722444, -0.24050423412481892, 0.2060983565732557, -0.1790474297777736,
                              0.15897562509339902, -0.156957140733813, 0.15497144076788297, -0.08651841221976067};
    const double p03 = (c[0] + c[1] * t) + (c[2] + c[3] * t) * t2;
    const double p47 = (c[4] + c[5] * t) + (c[6] + c[7] * t) * t2;
    const double p811 = (c[8] + c[9] * t) + (c[10] + c[11] * t) * t2;
    return e + t * ((p03 + p47 * t4) + p811 * t8);
}

}  // namespace ffmip
