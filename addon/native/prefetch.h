// Asking the memory system for cache lines ahead of their use: prefetch(), and
// the batch-wide policy of when the block loop asks for a block's texels
// (filter.cpp run_blocks; docs/decisions.md, "Texel prefetches").
#pragma once

#include <atomic>

namespace ffmip {

// Asks for the cache line holding address; no effect where the compiler has
// no way to.
// The empty volatile asm is a side effect the compiler must keep. GCC counts
// __builtin_prefetch as none, so a function whose only effect is prefetches
// (prefetch_cell, FFMFilter::prefetch_window) was found const and every call
// to it deleted as dead code: no texel prefetch was ever issued.
// tests/unit/test_prefetch.py compiles the callers and looks for them.
inline void prefetch(const void* address) {
#if defined(__GNUC__) || defined(__clang__)
    __builtin_prefetch(address);
    asm volatile("" : : "r"(address));
#else
    (void)address;
#endif
}

// When a block's texels are asked for: where the block is scattered (the
// default), for every block, or never. Results are the same under each; the
// other two are there to measure the first (benchmarks/prefetch.py).
enum class PrefetchPolicy : int { Scattered, Always, Never };

inline std::atomic<PrefetchPolicy> prefetch_policy_value{PrefetchPolicy::Scattered};
inline PrefetchPolicy prefetch_policy() { return prefetch_policy_value.load(std::memory_order_relaxed); }
// Sets the policy for the batches that start after it; returns the one before.
inline PrefetchPolicy set_prefetch_policy(PrefetchPolicy p) { return prefetch_policy_value.exchange(p); }

}  // namespace ffmip
