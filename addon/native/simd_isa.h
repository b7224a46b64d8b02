// Lane helpers that take the kernel copy's own instructions: include after
// isa_begin.h (simd.h's helpers are compiled before it, for the baseline, and
// cannot hold an AVX intrinsic). Each gives the bits of its generic form.
#pragma once

#include "color.h"
#include "simd.h"

#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
#include <immintrin.h>
#endif

namespace ffmip::FFMIP_ISA_NS {

// A texel's four channels widened to double, exactly. GCC 12 lowers the
// generic conversion to two halves through memory; the AVX instruction is one.
FFMIP_LANES_INLINE simd::Vec<double, 4> widen(const Color4& t) {
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
    return reinterpret_cast<simd::Vec<double, 4>>(_mm256_cvtps_pd(reinterpret_cast<__m128>(t.v)));
#else
    return __builtin_convertvector(t.v, simd::Vec<double, 4>);
#endif
}

// Four channels in double rounded to float, each as static_cast rounds it
// (to nearest): widen's inverse. One AVX instruction; GCC 12's generic
// conversion goes through memory there too.
FFMIP_LANES_INLINE Color4 narrow(const simd::Vec<double, 4>& c) {
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
    return {reinterpret_cast<Lanes4>(_mm256_cvtpd_ps(reinterpret_cast<__m256d>(c)))};
#else
    return {__builtin_convertvector(c, Lanes4)};
#endif
}

// Lane i: base[index[i]], the loads the lane loop below makes (AVX2 and
// AVX-512 gather them in one instruction); every index must be in bounds.
template <int L>
FFMIP_LANES_INLINE simd::Vec<double, L> gather(const double* base, const simd::Vec<int64_t, L>& index) {
#if defined(FFMIP_ISA_AVX512)
    // The masked form with every lane set: GCC 12's unmasked one starts from
    // an undefined register, which -Wmaybe-uninitialized reports.
    if constexpr (L == 8)
        return reinterpret_cast<simd::Vec<double, 8>>(
            _mm512_mask_i64gather_pd(_mm512_setzero_pd(), 0xff, reinterpret_cast<__m512i>(index), base, 8));
#endif
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
    if constexpr (L == 4)
        return reinterpret_cast<simd::Vec<double, 4>>(_mm256_i64gather_pd(base, reinterpret_cast<__m256i>(index), 8));
#endif
    simd::Vec<double, L> v;
    for (int i = 0; i < L; ++i) v[i] = base[index[i]];
    return v;
}

}  // namespace ffmip::FFMIP_ISA_NS
