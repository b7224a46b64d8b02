// Base-2 logarithms for the per-pixel level choice, read off the bits of a
// double: no libm call on the hot path, exact at powers of two.
#pragma once

#include <cstdint>
#include <cstring>

#include "simd.h"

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

// log2 m for m in [sqrt(1/2), sqrt(2)), given t = m - 1 (exact): t P(t), P a
// polynomial of degree 11 (tests/unit/test_log2.py fits it, prints the
// coefficients and checks the bound). T: double, or simd.h lanes of doubles.
template <class T>
FFMIP_LANES_INLINE T log2_mantissa(const T& t) {
    // P in pairs of terms (Estrin's scheme): no division and a chain four
    // multiply-adds deep, because the level this feeds is what every texel
    // address of trilinear waits on (the series of atanh in
    // s = (m - 1) / (m + 1) needs a division first).
    const T t2 = t * t, t4 = t2 * t2, t8 = t4 * t4;
    constexpr double c[12] = {1.4426950409375956, -0.7213475252297142, 0.48089832160240414, -0.3606727982121336,
                              0.2885405721722444, -0.24050423412481892, 0.2060983565732557, -0.1790474297777736,
                              0.15897562509339902, -0.156957140733813, 0.15497144076788297, -0.08651841221976067};
    const T p03 = (c[0] + c[1] * t) + (c[2] + c[3] * t) * t2;
    const T p47 = (c[4] + c[5] * t) + (c[6] + c[7] * t) * t2;
    const T p811 = (c[8] + c[9] * t) + (c[10] + c[11] * t) * t2;
    return t * ((p03 + p47 * t4) + p811 * t8);
}

// Subtracting the bits of sqrt(1/2) from those of x moves the exponent step to
// that point, so that the mantissa lands in [sqrt(1/2), sqrt(2)).
constexpr uint64_t kSqrtHalfBits = 0x3fe6a09e667f3bcdULL;

// log2 x for finite, normal x > 0, within 1e-10 of std::log2 (a MIP level's
// fraction only blends two levels, so this is far below anything visible).
// x = 2^e m with m in [sqrt(1/2), sqrt(2)), log2 x = e + log2_mantissa(m - 1).
// Exact at powers of two, where t = 0.
inline double log2_fast(double x) {
    uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    const uint64_t shifted = bits - kSqrtHalfBits;
    const int e = static_cast<int>(static_cast<int64_t>(shifted) >> 52);
    const uint64_t m_bits = bits - (static_cast<uint64_t>(static_cast<int64_t>(e)) << 52);
    double m;
    std::memcpy(&m, &m_bits, sizeof m);
    return e + log2_mantissa(m - 1.0);
}

// log2_fast on N lanes, the same bits in each.
template <int N>
FFMIP_LANES_INLINE simd::Vec<double, N> log2_fast(const simd::Vec<double, N>& x) {
    using U = simd::Vec<uint64_t, N>;
    const U bits = (U)x;
    const U shifted = bits - kSqrtHalfBits;
    // shifted >> 52 as a signed shift (which AVX2 lacks for 64-bit lanes):
    // the logical one, less 2^12 where the sign was set.
    const U e = (shifted >> 52) - ((shifted >> 63) << 12);
    const simd::Vec<double, N> m = (simd::Vec<double, N>)(bits - (e << 52));
    // e as a double, exactly (|e| < 2^51; no 64-bit conversion in AVX2): its
    // bits added to those of 1.5 * 2^52, whose unit in the last place is 1.
    constexpr uint64_t kMagicBits = 0x4338000000000000ULL;
    const simd::Vec<double, N> e_double = (simd::Vec<double, N>)(e + kMagicBits) - 6755399441055744.0;
    return e_double + log2_mantissa(m - 1.0);
}

}  // namespace ffmip
