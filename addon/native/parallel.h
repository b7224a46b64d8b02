// Running a batch on worker threads: parallel_for spreads chunks of a range
// over them; an InterruptScope lets the caller stop a long batch.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace ffmip {

// ---- Interruption ----------------------------------------------------------

// Thrown by check_interrupt() once the work it is part of must stop: the
// callers up to the InterruptScope's owner drop what they computed.
struct Interrupted : std::exception {
    const char* what() const noexcept override { return "interrupted"; }
};

// While one lives on a thread (its owner), the long work that thread starts,
// on it and on the workers of its parallel_for calls, can be stopped: `poll`,
// run on the owner only and at most every kInterruptPoll, says whether to stop
// (Python's bindings ask for a pending signal there, taking the GIL briefly).
// Once it has said so, every interrupted() of that work is true. Scopes nest
// per thread; the innermost counts.
class InterruptScope {
  public:
    static constexpr std::chrono::milliseconds kInterruptPoll{50};

    explicit InterruptScope(std::function<bool()> poll);
    ~InterruptScope();
    InterruptScope(const InterruptScope&) = delete;
    InterruptScope& operator=(const InterruptScope&) = delete;

    // Whether poll has said to stop.
    bool stopped() const { return stop_.load(std::memory_order_relaxed); }
    // stopped(), after calling poll where this is the owner's thread and
    // kInterruptPoll has passed since its last call.
    bool check();

  private:
    std::function<bool()> poll_;
    std::thread::id owner_;
    std::chrono::steady_clock::time_point next_poll_;
    std::atomic<bool> stop_{false};
    InterruptScope* outer_;
};

// The scope whose work this thread does now, or null.
InterruptScope* current_interrupt_scope();

// Whether the work this thread does must stop (InterruptScope::check; false
// outside any scope). Reads the clock on the owner's thread: call it between
// blocks of work (chunks of pixels, rows, a few thousand steps), not per texel.
inline bool interrupted() {
    InterruptScope* scope = current_interrupt_scope();
    return scope && scope->check();
}

// Throws Interrupted where interrupted().
inline void check_interrupt() {
    if (interrupted()) throw Interrupted();
}

// Makes `scope`'s work this thread's for its lifetime: a pool thread running a
// chunk of the owner's batch (no-op for null or the scope already current).
class AdoptInterruptScope {
  public:
    explicit AdoptInterruptScope(InterruptScope* scope);
    ~AdoptInterruptScope();
    AdoptInterruptScope(const AdoptInterruptScope&) = delete;
    AdoptInterruptScope& operator=(const AdoptInterruptScope&) = delete;

  private:
    InterruptScope* saved_;
};

// ---- Worker threads --------------------------------------------------------

// Threads `threads` asks for: itself where positive, else one per core.
int worker_count(int threads);

// Runs task(0) on the calling thread, and task(1) .. task(count - 1) on the
// threads of a process-wide pool that wake before task(0) returns; a task no
// thread takes by then is not run, so the caller never waits for a thread that
// has yet to wake (a kernel wake-up: docs/performance.md gives its cost).
// Returns when every task taken has returned; while it waits for them, the
// caller keeps calling interrupted(), so its scope's poll runs on time. task
// must not throw. Where
// another caller's batch holds the pool, or no thread can be started, fewer
// tasks run: parallel_for's workers share all the chunks, so task(0) alone
// still finishes the range. A child process after fork() gets a pool of its own.
void run_on_workers(int count, const std::function<void(int)>& task);

// How long, in microseconds, a pool thread that has finished its part of a
// batch keeps polling for the next one before it sleeps (default 5000; 0:
// sleep at once). A sleeping thread is woken through the kernel, which delays
// the call, so calls that follow each other within this time start on threads
// already awake. OpenMP runtimes poll the same way before they sleep. Polling
// keeps a core busy: set 0 where other work needs it. Takes effect from the
// next batch a thread finishes.
void set_worker_spin_us(int64_t microseconds);
int64_t worker_spin_us();
// Whether a pool thread is polling for a batch now: one would start on it
// without a kernel wake.
bool workers_polling();

// Runs body(begin, end) over [0, n) in chunks of at most `chunk`, with
// `threads` workers (0: one per core); on the calling thread where the range
// is one chunk. The first exception a body throws stops the others early and
// is rethrown here. Every worker asks interrupted() before each chunk: once
// the caller's InterruptScope says stop, none starts another, and this throws
// Interrupted after they return (the range is not finished: never a partial
// result that looks whole). A body whose chunk can run long (seconds) calls
// check_interrupt() itself now and then.
//  * Each worker walks its own contiguous share of the chunks, so the items
//    (pixels) one core works on lie side by side, as do the texels they read;
//    a worker done with its share takes chunks from the others' shares. Small
//    ranges get smaller chunks (at least 16 a worker), so the caller can take
//    over the work of a thread that is slow to wake.
//  * The caller works too, below a gap of unused stack (run_on_workers). What
//    the workers share (the body and what it refers to) lives on the caller's
//    stack, just above the frames where it writes its per-pixel state: without
//    the gap a cache line could hold both and pass between the cores at every
//    pixel (false sharing), at a cost that varied with the stack's address.
template <class Body>
void parallel_for(int64_t n, int64_t chunk, int threads, Body&& body) {
    const int workers = static_cast<int>(std::min<int64_t>(worker_count(threads), (n + chunk - 1) / chunk));
    if (workers <= 1) {
        for (int64_t begin = 0; begin < n; begin += chunk) {
            check_interrupt();
            body(begin, std::min(n, begin + chunk));
        }
        return;
    }
    chunk = std::clamp<int64_t>(n / (16 * workers), 1, chunk);
    const int64_t chunks = (n + chunk - 1) / chunk;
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
    InterruptScope* const scope = current_interrupt_scope();
    run_on_workers(workers, [&](int k) {
        const AdoptInterruptScope adopt(scope);
        try {
            for (int v = 0; v < workers; ++v) {
                Share& share = shares[(k + v) % workers];
                for (int64_t c; (c = share.next.fetch_add(1)) < share.end;) {
                    check_interrupt();
                    body(c * chunk, std::min(n, (c + 1) * chunk));
                }
            }
        } catch (...) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (!error) error = std::current_exception();
            for (Share& share : shares) share.next = share.end;  // stop the others early
        }
    });
    if (error) std::rethrow_exception(error);
    // Stopped while the last chunks ran, unseen by the workers: the range is
    // whole, but the work it belongs to stops here, not at its next check.
    if (scope && scope->stopped()) throw Interrupted();
}

}  // namespace ffmip
