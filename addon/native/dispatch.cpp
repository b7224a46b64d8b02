// filter.h's entry points: the batch's worker count, and the call into the
// active kernel copy (isa.h).
#include <algorithm>

#include "isa.h"
#include "kernels.h"
#include "parallel.h"

namespace ffmip {

namespace {

// Pixels each worker must have before a batch takes it: waking a sleeping
// pool thread delays the caller, so a worker should get several times that
// delay of work, or two threads are slower than one (`benchmarks/threads.py`
// times calls of growing size; docs/performance.md has the figures). A quarter
// as many do while a pool thread polls for work (workers_polling()), which
// starts without a kernel wake. The counts differ by mode as the per-pixel
// costs do (benchmarks/filter_modes.py).
int64_t pixels_per_worker(Mode mode) {
    switch (mode) {
        case Mode::Nearest:
        case Mode::Bilinear:
        case Mode::Trilinear: return 4096;
        case Mode::FootprintAssembly:
        case Mode::FFM:
        case Mode::FFMAdaptive: return 1024;
        case Mode::FFMExact: return 512;
        case Mode::EWA: return 256;
        case Mode::Supersample:
        case Mode::Reference: return 128;
    }
    return 1024;
}

}  // namespace

int batch_workers(int64_t n, Mode mode, int threads) {
    const int64_t per_worker = pixels_per_worker(mode) / (workers_polling() ? 4 : 1);
    return static_cast<int>(std::clamp<int64_t>(n / per_worker, 1, worker_count(threads)));
}

void filter_batch(const MipMap& mip, const double* quads, int64_t n, const FilterOptions& opt,
                  const FilterOutput& out) {
    switch (active_isa()) {
#if defined(FFMIP_HAVE_AVX512)
        case Isa::AVX512: return avx512::filter_batch(mip, quads, n, opt, out);
#endif
#if defined(FFMIP_HAVE_AVX2)
        case Isa::AVX2: return avx2::filter_batch(mip, quads, n, opt, out);
#endif
        default: return baseline::filter_batch(mip, quads, n, opt, out);
    }
}

void paper_premise_batch(const MipMap& mip, const double* quads, int64_t n, int M, Snapping snapping,
                         int threads, uint8_t* result) {
    switch (active_isa()) {
#if defined(FFMIP_HAVE_AVX512)
        case Isa::AVX512: return avx512::paper_premise_batch(mip, quads, n, M, snapping, threads, result);
#endif
#if defined(FFMIP_HAVE_AVX2)
        case Isa::AVX2: return avx2::paper_premise_batch(mip, quads, n, M, snapping, threads, result);
#endif
        default: return baseline::paper_premise_batch(mip, quads, n, M, snapping, threads, result);
    }
}

}  // namespace ffmip
