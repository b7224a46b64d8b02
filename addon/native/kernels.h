// The batch entry points of each kernel copy (isa.h): the same functions as
// filter.h's, which dispatch to the active copy's. A copy's namespace is
// declared only where this build compiles it (FFMIP_HAVE_AVX2 and _AVX512:
// on x86-64 with GCC, CMakeLists.txt).
#pragma once

#include <cstdint>

#include "filter.h"

#define FFMIP_DECLARE_KERNELS(ns)                                                                           \
    namespace ns {                                                                                          \
    void filter_batch(const MipMap& mip, const double* quads, int64_t n, const FilterOptions& opt,         \
                      const FilterOutput& out);                                                             \
    void paper_premise_batch(const MipMap& mip, const double* quads, int64_t n, int M, Snapping snapping,  \
                             int threads, uint8_t* result);                                                 \
    }

namespace ffmip {
FFMIP_DECLARE_KERNELS(baseline)
#if defined(FFMIP_HAVE_AVX2)
FFMIP_DECLARE_KERNELS(avx2)
#endif
#if defined(FFMIP_HAVE_AVX512)
FFMIP_DECLARE_KERNELS(avx512)
#endif
}  // namespace ffmip

#undef FFMIP_DECLARE_KERNELS
