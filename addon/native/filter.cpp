// The batch entry point: prepares each footprint, dispatches on the mode, and
// spreads the batch over worker threads. Pixels are independent, so the result
// is bit-identical for any thread count.
#include "filter.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "sampling.h"

namespace ffmip {

namespace {

// Runs body(begin, end) over [0, n) in chunks, with `threads` workers (0: one
// per core).
//  * Each worker walks its own contiguous share of the chunks, so the pixels
//    one core filters lie side by side, as do the texels they read; a worker
//    done with its share takes chunks from the others' shares.
//  * With more than one worker the calling thread only waits. What the workers
//    share (the filter object, the closures) lives on its stack, just above
//    the frames where a working caller would write its per-pixel state: a
//    cache line holding both passed between the cores at every pixel, and two
//    threads of FFM took 1.2 to 1.9 times one thread's CPU time, varying from
//    run to run with the stack's address (a kilobyte of padding between the
//    two cured it as well). The workers have stacks of their own.
template <class Body>
void parallel_for(int64_t n, int threads, Body&& body) {
    constexpr int64_t kChunk = 1024;
    const int64_t chunks = (n + kChunk - 1) / kChunk;
    int workers = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    workers = static_cast<int>(std::min<int64_t>(workers, chunks));
    if (workers <= 1) {
        for (int64_t begin = 0; begin < n; begin += kChunk) body(begin, std::min(n, begin + kChunk));
        return;
    }
    struct alignas(64) Share {  // a cache line each: workers count on their own
        std::atomic<int64_t> next;
        int64_t end;
    };
    std::vector<Share> shares(workers);
    for (int k = 0; k < workers; ++k) {
        shares[k].next = chunks * k / workers;
        shares[k].end = chunks * (k + 1) / workers;
    }
    std::exception_ptr error;
    std::mutex error_mutex;
    auto work = [&](int k) {
        try {
            for (int v = 0; v < workers; ++v) {
                Share& share = shares[(k + v) % workers];
                for (int64_t c; (c = share.next.fetch_add(1)) < share.end;)
                    body(c * kChunk, std::min(n, (c + 1) * kChunk));
            }
        } catch (...) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (!error) error = std::current_exception();
            for (Share& share : shares) share.next = share.end;  // stop the others early
        }
    };
    std::vector<std::thread> pool;
    for (int k = 0; k < workers; ++k) pool.emplace_back(work, k);
    for (auto& t : pool) t.join();
    if (error) std::rethrow_exception(error);
}

// Runs sample(fp) over the batch: the mode is dispatched once per batch, so
// each mode's loop is compiled with its filter inlined.
template <class SampleFn>
void run_batch(const MipMap& mip, const double* quads, int64_t n, int threads, const FilterOutput& out,
               SampleFn&& sample) {
    const int C = mip.channels();
    parallel_for(n, threads, [&](int64_t begin, int64_t end) {
        for (int64_t k = begin; k < end; ++k) {
            Footprint fp;
            Sample s;  // Invalid: colour 0, level 0, no texels
            if (make_footprint(mip, quads + 8 * k, fp)) s = sample(fp);
            float* color = out.colors + k * C;
            if (C == 4) {
                std::memcpy(color, s.color.v, sizeof s.color.v);  // one 16-byte store
            } else {
                for (int c = 0; c < C; ++c) color[c] = s.color.v[c];
            }
            out.level[k] = s.level;
            out.texels[k] = s.texels;
            out.path[k] = static_cast<uint8_t>(s.path);
        }
    });
}

}  // namespace

void filter_batch(const MipMap& mip, const double* quads, int64_t n, const FilterOptions& opt,
                  const FilterOutput& out) {
    // Level 0 is all that these modes read; the others need the pyramid.
    const bool level0_only = opt.mode == Mode::Nearest || opt.mode == Mode::Bilinear ||
                             opt.mode == Mode::Reference || opt.mode == Mode::Supersample;
    if (!level0_only) mip.build_pyramid();
    FFMFilter ffm(mip, opt);
    auto run = [&](auto&& sample) { run_batch(mip, quads, n, opt.threads, out, sample); };
    switch (opt.mode) {
        case Mode::Nearest: return run([&](const Footprint& fp) { return sample_nearest(mip, fp); });
        case Mode::Bilinear: return run([&](const Footprint& fp) { return sample_bilinear(mip, fp); });
        case Mode::Trilinear: return run([&](const Footprint& fp) { return sample_trilinear(mip, fp); });
        case Mode::FootprintAssembly:
            return run([&](const Footprint& fp) { return sample_footprint_assembly(mip, fp, opt.fa_max_probes); });
        case Mode::FFM: return run([&](const Footprint& fp) { return ffm.fixed(fp); });
        case Mode::FFMAdaptive: return run([&](const Footprint& fp) { return ffm.adaptive(fp); });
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
    parallel_for(n, threads, [&](int64_t begin, int64_t end) {
        for (int64_t k = begin; k < end; ++k) {
            Footprint fp;
            result[k] = make_footprint(mip, quads + 8 * k, fp) ? ffm.paper_premise(fp) : 2;
        }
    });
}

}  // namespace ffmip
