// One kernel copy's batch entry points (kernels.h; isa.h says which copies
// exist): prepares each footprint, dispatches on the mode, and spreads the
// batch over worker threads. Pixels are independent, so the result is
// bit-identical for any thread count.
#include "kernels.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "parallel.h"
#include "ewa.h"
#include "ffm_internal.h"  // FFMFilter::prefetch_window, inline, for Plans
#include "footprint_assembly.h"
#include "prefetch.h"
#include "sampling.h"
#include "simd.h"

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

// Blocks that share one FootprintBlock::scattered() answer under
// PrefetchPolicy::Scattered: a batch's order and sizes change slowly, and
// asking every block cost an image's pixels (which never ask) 2-4% in
// trilinear.
constexpr int kBlocksPerScatterTest = 4;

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

constexpr int kLanes = simd::kDoubleLanes;

// The footprints of a block of a chunk's pixels. Value-initialized, so lanes
// past a chunk's end read finite corners (those of earlier pixels or zeros).
struct FootprintBlock {
    Footprint fp[kBlock];
    bool valid[kBlock] = {};
    int count = 0;  // pixels in the block

    // Pixels k up to kBlock and end, with prefetches for those kPrefetchAhead
    // further on (batch of n).
    void fill(const MipMap& mip, const double* quads, int64_t k, int64_t end, int64_t n) {
        count = static_cast<int>(std::min<int64_t>(kBlock, end - k));
        // The corners stream in at 64 bytes a pixel, and the hardware's own
        // prefetching did not keep up: the cheap modes waited on them.
        for (int64_t a = k + kPrefetchAhead; a < std::min(k + count + kPrefetchAhead, n); ++a)
            prefetch(quads + 8 * a);
        for (int g = 0; g < count; g += kLanes)
            make_footprints<kLanes>(mip, quads + 8 * (k + g), std::min(kLanes, count - g), fp + g, valid + g);
    }

    // Whether the block's texels are worth asking for ahead: its footprints
    // are scattered, in place (the first and last lie further apart than
    // count of the larger one's widths, as in a batch in random order) or in
    // size (one is over twice as wide as the other: they read different
    // levels). A width is the longer diagonal's longer axis. An image's
    // neighbouring pixels are neither: their texels are those the pixels
    // before read (in cache) or next to them (the hardware's own prefetching
    // streams those), and asking for them cost more than it saved
    // (docs/decisions.md, "Texel prefetches").
    bool scattered() const {
        const Quad &a = fp[0].uv, &b = fp[count - 1].uv;
        auto width = [](const Quad& q) {
            const Vec2 d02 = q.p[2] - q.p[0], d13 = q.p[3] - q.p[1];
            return std::max(std::max(std::abs(d02.x), std::abs(d02.y)), std::max(std::abs(d13.x), std::abs(d13.y)));
        };
        const double apart = std::max(std::abs(a.p[0].x - b.p[0].x), std::abs(a.p[0].y - b.p[0].y));
        const double wa = width(a), wb = width(b);
        return apart > count * std::max(wa, wb) || std::max(wa, wb) > 2 * std::min(wa, wb);
    }
};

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
        FootprintBlock block;
        for (int64_t k = begin; k < end; k += kBlock) {
            block.fill(mip, quads, k, end, n);
            for (int i = 0; i < block.count; ++i) {
                // Built in place (no copy of a returned Sample, whose fields a
                // copy would read back in wider loads than the filter stored
                // them with: a store-forwarding stall). Sample{}: Invalid,
                // colour 0, level 0, no texels.
                const Sample s = block.valid[i] ? sample(block.fp[i]) : Sample{};
                store(o, C, k + i, s);
            }
        }
    });
}

// A block filter over the batch: Plans<kBlock> (sampling.h, ffm.h) works out a
// block's texel addresses (in lanes, where it can), asks for one pixel's
// texels and filters it, each step given the filter f (the MipMap, or the
// FFMFilter). Each block is planned, and where it is scattered (or as
// prefetch_policy() says) its texels asked for, while the one before it is
// finished.
template <template <int> class Plans, class Filter>
void run_blocks(Filter& f, const MipMap& mip, const double* quads, int64_t n, int threads, const FilterOutput& out) {
    const PrefetchPolicy policy = prefetch_policy();
    parallel_for(n, kChunk, threads, [&](int64_t begin, int64_t end) {
        const int C = mip.channels();
        const FilterOutput o = out;
        struct Planned {
            FootprintBlock fps;
            Plans<kBlock> plans;
        } blocks[2] = {};
        bool ask = policy == PrefetchPolicy::Always;
        int blocks_to_test = 0;  // blocks left that take the last scattered() answer
        auto start = [&](Planned& b, int64_t k) {
            b.fps.fill(mip, quads, k, end, n);
            b.plans.plan(f, b.fps.fp);
            if (policy == PrefetchPolicy::Scattered && blocks_to_test-- == 0) {
                ask = b.fps.scattered();
                blocks_to_test = kBlocksPerScatterTest - 1;
            }
            if (!ask) return;
            for (int i = 0; i < b.fps.count; ++i)
                if (b.fps.valid[i]) b.plans.prefetch(f, i);
        };
        start(blocks[0], begin);
        for (int64_t k = begin, j = 0; k < end; k += kBlock, j ^= 1) {
            if (k + kBlock < end) start(blocks[j ^ 1], k + kBlock);
            const Planned& b = blocks[j];
            for (int i = 0; i < b.fps.count; ++i) {
                const Sample s = b.fps.valid[i] ? b.plans.finish(f, i) : Sample{};
                store(o, C, k + i, s);
            }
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
        case Mode::Nearest: return run_blocks<NearestPlans>(mip, mip, quads, n, threads, out);
        case Mode::Bilinear: return run_blocks<BilinearPlans>(mip, mip, quads, n, threads, out);
        case Mode::Trilinear: return run_blocks<TrilinearPlans>(mip, mip, quads, n, threads, out);
        case Mode::FootprintAssembly: {
            const FootprintAssembly fa{mip, opt.fa_max_probes};
            return run_blocks<FootprintAssemblyPlans>(fa, mip, quads, n, threads, out);
        }
        case Mode::FFM: return run_blocks<FFMFilter::Plans>(ffm, mip, quads, n, threads, out);
        case Mode::FFMAdaptive: return run_blocks<FFMFilter::AdaptivePlans>(ffm, mip, quads, n, threads, out);
        case Mode::FFMExact: return run_blocks<FFMFilter::ExactPlans>(ffm, mip, quads, n, threads, out);
        case Mode::EWA: {
            const Ewa ewa{mip, opt.ewa_max_anisotropy};
            return run_blocks<EwaPlans>(ewa, mip, quads, n, threads, out);
        }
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
        FootprintBlock block;
        for (int64_t k = begin; k < end; k += kBlock) {
            block.fill(mip, quads, k, end, n);
            for (int i = 0; i < block.count; ++i) result[k + i] = block.valid[i] ? ffm.paper_premise(block.fp[i]) : 2;
        }
    });
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
