// Running a batch on worker threads: parallel_for spreads chunks of a range
// over them.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <vector>

namespace ffmip {

// Threads `threads` asks for: itself where positive, else one per core.
int worker_count(int threads);

// Runs task(k) for k in [0, count) at once: task(0) on the calling thread,
// the others on threads started for the call (threads started once and kept
// asleep between batches were no faster on the development VM, where waking
// a sleeping core costs about what starting a thread does). task must not
// throw. Where no more threads can be started, fewer tasks run: parallel_for's
// workers share all the chunks, so fewer of them still finish the range.
void run_on_workers(int count, const std::function<void(int)>& task);

// Runs body(begin, end) over [0, n) in chunks of `chunk`, with `threads`
// workers (0: one per core); on the calling thread where one worker is all
// there is. The first exception a body throws stops the others early and is
// rethrown here.
//  * Each worker walks its own contiguous share of the chunks, so the items
//    (pixels) one core works on lie side by side, as do the texels they read;
//    a worker done with its share takes chunks from the others' shares.
//  * The caller works too, below a gap of unused stack (run_on_workers). What
//    the workers share (the body and what it refers to) lives on the caller's
//    stack, just above the frames where it writes its per-pixel state: without
//    the gap a cache line could hold both and pass between the cores at every
//    pixel, and two threads of FFM took 1.2 to 1.9 times one thread's CPU
//    time, varying from run to run with the stack's address.
template <class Body>
void parallel_for(int64_t n, int64_t chunk, int threads, Body&& body) {
    const int64_t chunks = (n + chunk - 1) / chunk;
    const int workers = static_cast<int>(std::min<int64_t>(worker_count(threads), chunks));
    if (workers <= 1) {
        for (int64_t begin = 0; begin < n; begin += chunk) body(begin, std::min(n, begin + chunk));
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
    run_on_workers(workers, [&](int k) {
        try {
            for (int v = 0; v < workers; ++v) {
                Share& share = shares[(k + v) % workers];
                for (int64_t c; (c = share.next.fetch_add(1)) < share.end;)
                    body(c * chunk, std::min(n, (c + 1) * chunk));
            }
        } catch (...) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (!error) error = std::current_exception();
            for (Share& share : shares) share.next = share.end;  // stop the others early
        }
    });
    if (error) std::rethrow_exception(error);
}

}  // namespace ffmip
