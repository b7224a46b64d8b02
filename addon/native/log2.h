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
// x = 2^e m with m in [sqrt(1/2), sqrt(2)); log2 m = 2 atanh(s) / ln 2 with
// s = (m - 1) / (m + 1), |s| < 0.172, by its odd series to s^11. Exact at
// powers of two, where m = 1 and s = 0.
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
    const double s = (m - 1.0) / (m + 1.0), s2 = s * s, s4 = s2 * s2, s8 = s4 * s4;
    constexpr double k = 2.8853900817779268;  // 2 / ln 2
    // In pairs (Estrin's scheme): a chain of three multiplies deep, not five
    // multiply-adds; the level it feeds is what every texel address waits on.
    const double series = ((1.0 + s2 * (1.0 / 3)) + s4 * (1.0 / 5 + s2 * (1.0 / 7))) +
                          s8 * (1.0 / 9 + s2 * (1.0 / 11));
    return e + k * s * series;
}

}  // namespace ffmip
