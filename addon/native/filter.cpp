// One kernel copy's batch entry points (kernels.h; isa.h says which copies
// exist): prepares each footprint, dispatches on the mode, and spreads the
// batch over worker threads. Pixels are independent, so the result is
// bit-identical for any thread count.
#include "kernels.h"

#include <algorithm>
#include <cstring>

#include "parallel.h"
#include "ffm.h"
#include "sampling.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS {

namespace {

// Pixels a worker takes at a time: small enough that the workers finish close
// together, large enough that taking one costs next to nothing.
constexpr int64_t kChunk = 256;

// Pixels a worker takes at a time in `opt`'s mode: kChunk, fewer where a pixel
// costs more than kSamplesPerChunk / kChunk bilinear samples (supersample's n^2,
// up to 65536). Workers ask whether to stop between chunks (parallel.h), so a
// chunk's cost bounds how long Ctrl-C waits.
constexpr int64_t kSamplesPerChunk = kChunk * 64;
int64_t chunk_pixels(const FilterOptions& opt) {
    if (opt.mode != Mode::Supersample) return kChunk;
    return std::clamp<int64_t>(kSamplesPerChunk / (int64_t{opt.supersample} * opt.supersample), 1, kChunk);
}

// Pixels ahead whose corners the batch loop asks the memory system for.
constexpr int64_t kPrefetchAhead = 16;

// Writes pixel k's sample to the outputs (C channels).
inline void store(const FilterOutput& o, int C, int64_t k, const Sample& s) {
    float* color = o.colors + k * C;
    if (C == 4) {
        std::memcpy(color, &s.color.v, sizeof s.color.v);  // one 16-byte store
    } else {
        for (int c = 0; c < C; ++c) color[c] = s.color.v[c];
    }
    o.level[k] = s.level;
    o.texels[k] = s.texels;
    o.path[k] = static_cast<uint8_t>(s.path);
}

// Runs sample(fp) over the batch: the mode is dispatched once per batch, so
// each mode's loop is compiled with its filter inlined.
template <class SampleFn>
void run_batch(const MipMap& mip, const double* quads, int64_t n, int64_t chunk, int threads,
               const FilterOutput& out, SampleFn&& sample) {
    parallel_for(n, chunk, threads, [&](int64_t begin, int64_t end) {
        // Locals, not references: the byte store to path may alias anything
        // in memory, which made every pixel reload the channel count and the
        // output pointers.
        const int C = mip.channels();
        const FilterOutput o = out;
        for (int64_t k = begin; k < end; ++k) {
            // The corners stream in at 64 bytes a pixel, and the hardware's own
            // prefetching did not keep up: the cheap modes waited on them.
            if (k + kPrefetchAhead < n) prefetch(quads + 8 * (k + kPrefetchAhead));
            Footprint fp;
            // Built in place (no copy of a returned Sample, whose fields a
            // copy would read back in wider loads than the filter stored
            // them with: a store-forwarding stall). Sample{}: Invalid,
            // colour 0, level 0, no texels.
            const Sample s = make_footprint(mip, quads + 8 * k, fp) ? sample(fp) : Sample{};
            store(o, C, k, s);
        }
    });
}

// run_batch for a filter in two steps: prepare(pending), once make_footprint
// has filled pending.fp, for each pixel one ahead of finish(pending), so that
// what the next pixel reads is on its way from memory while this one is
// finished. (Looking further ahead gained nothing more.)
template <class Pending, class Prepare, class Finish>
void run_batch_ahead(const MipMap& mip, const double* quads, int64_t n, int threads, const FilterOutput& out,
                     Prepare&& prepare, Finish&& finish) {
    parallel_for(n, kChunk, threads, [&](int64_t begin, int64_t end) {
        const int C = mip.channels();
        const FilterOutput o = out;
        Pending pending[2];
        bool valid[2];
        auto start = [&](int64_t k) {
            Pending& next = pending[k & 1];
            valid[k & 1] = make_footprint(mip, quads + 8 * k, next.fp);
            if (valid[k & 1]) prepare(next);
        };
        start(begin);
        for (int64_t k = begin; k < end; ++k) {
            if (k + kPrefetchAhead < n) prefetch(quads + 8 * (k + kPrefetchAhead));
            if (k + 1 < end) start(k + 1);
            const Sample s = valid[k & 1] ? finish(pending[k & 1]) : Sample{};
            store(o, C, k, s);
        }
    });
}

}  // namespace

void filter_batch(const MipMap& mip, const double* quads, int64_t n, const FilterOptions& given,
                  const FilterOutput& out) {
    const FilterOptions opt = with_preset(given);
    // Level 0 is all that these modes read; the others need the pyramid.
    const bool level0_only = opt.mode == Mode::Nearest || opt.mode == Mode::Bilinear ||
                             opt.mode == Mode::Reference || opt.mode == Mode::Supersample;
    if (!level0_only) mip.build_pyramid();
    // Built here, on the caller's thread, which polls for interruption while
    // it builds; the workers would wait on its mutex.
    if (opt.mode == Mode::Reference) mip.row_prefix();
    FFMFilter ffm(mip, opt);
    const int threads = batch_workers(n, opt.mode, opt.threads);
    auto run = [&](auto&& sample) { run_batch(mip, quads, n, chunk_pixels(opt), threads, out, sample); };
    switch (opt.mode) {
        case Mode::Nearest: return run([&](const Footprint& fp) { return sample_nearest(mip, fp); });
        case Mode::Bilinear: return run([&](const Footprint& fp) { return sample_bilinear(mip, fp); });
        case Mode::Trilinear:
            return run_batch_ahead<TrilinearPending>(
                mip, quads, n, threads, out, [&](TrilinearPending& p) { prepare_trilinear(mip, p); },
                [&](const TrilinearPending& p) { return finish_trilinear(mip, p); });
        case Mode::FootprintAssembly:
            return run([&](const Footprint& fp) { return sample_footprint_assembly(mip, fp, opt.fa_max_probes); });
        case Mode::FFM:
            return run_batch_ahead<FFMFilter::Pending>(
                mip, quads, n, threads, out, [&](FFMFilter::Pending& p) { ffm.prepare(p); },
                [&](const FFMFilter::Pending& p) { return ffm.finish(p); });
        case Mode::FFMAdaptive:
            return run_batch_ahead<FFMFilter::AdaptivePending>(
                mip, quads, n, threads, out, [&](FFMFilter::AdaptivePending& p) { ffm.prepare_adaptive(p); },
                [&](const FFMFilter::AdaptivePending& p) { return ffm.finish_adaptive(p); });
        case Mode::FFMExact: return run([&](const Footprint& fp) { return ffm.exact(fp); });
        case Mode::EWA: return run([&](const Footprint& fp) { return sample_ewa(mip, fp, opt.ewa_max_anisotropy); });
        case Mode::Reference: return run([&](const Footprint& fp) { return sample_reference(mip, fp); });
        case Mode::Supersample: return run([&](const Footprint& fp) { return sample_supersample(mip, fp, opt.supersample); });
    }
}

void paper_premise_batch(const MipMap& mip, const double* quads, int64_t n, int M, Snapping snapping,
                         int threads, uint8_t* result) {
    FilterOptions opt;
    opt.M = M;
    opt.snapping = snapping;
    FFMFilter ffm(mip, opt);
    // The FFM plan per pixel: FFM's share of work per worker.
    parallel_for(n, kChunk, batch_workers(n, Mode::FFM, threads), [&](int64_t begin, int64_t end) {
        for (int64_t k = begin; k < end; ++k) {
            Footprint fp;
            result[k] = make_footprint(mip, quads + 8 * k, fp) ? ffm.paper_premise(fp) : 2;
        }
    });
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
