// Worker threads for parallel_for: a process-wide pool whose threads poll for
// the next batch for a while after each one, then sleep.
#include "parallel.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <system_error>
#include <thread>
#include <utility>

#ifndef _WIN32
#include <pthread.h>
#endif
#if defined(__x86_64__) || defined(_M_X64) || defined(__i386__) || defined(_M_IX86)
#include <immintrin.h>
#endif

namespace ffmip {

int worker_count(int threads) {
    return threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

namespace {

// The scope whose work the thread does (InterruptScope, AdoptInterruptScope).
thread_local InterruptScope* current_scope = nullptr;

// fork()s this process descends from: a child's handler counts each one, so
// a BuildLock taken in an ancestor counts as released (build_lock.h).
std::atomic<uint64_t> forks{0};
#ifndef _WIN32
[[maybe_unused]] const int forks_counted = pthread_atfork(nullptr, nullptr, [] { forks.fetch_add(1, std::memory_order_relaxed); });
#endif

}  // namespace

uint64_t fork_generation() { return forks.load(std::memory_order_relaxed); }

InterruptScope::InterruptScope(std::function<bool()> poll)
    : poll_(std::move(poll)), owner_(std::this_thread::get_id()),
      next_poll_(std::chrono::steady_clock::now() + kInterruptPoll), outer_(current_scope) {
    current_scope = this;
}

InterruptScope::~InterruptScope() { current_scope = outer_; }

bool InterruptScope::check() {
    if (stopped()) return true;
    if (std::this_thread::get_id() != owner_) return false;
    const auto now = std::chrono::steady_clock::now();
    if (now < next_poll_) return false;
    if (poll_()) stop_.store(true, std::memory_order_relaxed);
    // From after the poll: taking the GIL may have waited for another thread.
    next_poll_ = std::chrono::steady_clock::now() + kInterruptPoll;
    return stopped();
}

InterruptScope* current_interrupt_scope() { return current_scope; }

AdoptInterruptScope::AdoptInterruptScope(InterruptScope* scope) : saved_(current_scope) {
    if (scope) current_scope = scope;
}

AdoptInterruptScope::~AdoptInterruptScope() { current_scope = saved_; }

namespace {

std::atomic<int64_t> spin_us{5000};

// A hint to the core that this thread is polling (on x86 it also frees the
// other hyper-thread's share of the core meanwhile).
inline void cpu_relax() {
#if defined(__x86_64__) || defined(_M_X64) || defined(__i386__) || defined(_M_IX86)
    _mm_pause();
#elif defined(__aarch64__)
    __asm__ __volatile__("yield");
#endif
}

// Not inlined, whatever link-time optimisation would do: the gap must lie in
// a frame of its own, between the caller's frames and task(0)'s.
#if defined(_MSC_VER)
__declspec(noinline)
#else
__attribute__((noinline))
#endif
void run_below_gap(const std::function<void(int)>& task) {
    // 256 bytes of stack that nothing writes while the caller works: the
    // caller's per-pixel frames sit below it, what the workers read above.
    volatile char gap[256];
    gap[0] = gap[sizeof gap - 1] = 0;
    task(0);
}

// Detached threads that wait for batches. Never destroyed: its threads wait on
// its condition variables until the process ends.
class WorkerPool {
  public:
    // task(0) on the caller; task(1 .. count-1) for the pool threads that wake
    // before task(0) returns. False, running nothing, when another caller's
    // batch holds the pool.
    bool try_run(int count, const std::function<void(int)>& task) {
        std::unique_lock<std::mutex> turn(turn_, std::try_to_lock);
        if (!turn.owns_lock()) return false;
        {
            std::lock_guard<std::mutex> lock(mutex_);
            try {
                // A thread started here counts batches from the last one, so it takes part in this one.
                for (; started_ < count - 1; ++started_) std::thread(&WorkerPool::serve, this, batch_.load()).detach();
            } catch (const std::system_error&) {
                // Out of threads: fewer take part.
            }
            task_ = &task;
            count_ = count;
            next_ = 1;
            open_ = true;
            ++batch_;
        }
        wake_.notify_all();
        run_below_gap(task);
        std::unique_lock<std::mutex> lock(mutex_);
        open_ = false;  // a thread that wakes from now on takes nothing
        if (running_ > 0) {
            // The others are on their last chunks. Waiting for them on the
            // condition variable let this thread's core go idle, and waking
            // it again could take longer than those chunks. A chunk slower
            // than the spin's bound gets the condition variable.
            lock.unlock();
            const auto give_up = std::chrono::steady_clock::now() + std::chrono::microseconds(200);
            while (running_.load(std::memory_order_acquire) > 0 && std::chrono::steady_clock::now() < give_up) {
            }
            lock.lock();
        }
        // The caller's scope polls while the others finish (a chunk can run
        // for seconds): without the GIL held, as the poll takes it.
        while (!done_.wait_for(lock, std::chrono::milliseconds(10), [&] { return running_ == 0; })) {
            lock.unlock();
            interrupted();
            lock.lock();
        }
        task_ = nullptr;
        return true;
    }

    // Whether a thread is in poll_for_batch().
    bool polling() const { return polling_.load(std::memory_order_relaxed) > 0; }

  private:
    void serve(uint64_t seen) {
        std::unique_lock<std::mutex> lock(mutex_);
        for (;;) {
            if (batch_ == seen) {
                lock.unlock();
                poll_for_batch(seen);
                lock.lock();
            }
            wake_.wait(lock, [&] { return batch_ != seen; });
            seen = batch_;
            if (!open_ || next_ >= count_) continue;
            const int k = next_++;
            const std::function<void(int)>* task = task_;
            ++running_;
            lock.unlock();
            (*task)(k);
            lock.lock();
            if (--running_ == 0) done_.notify_one();
        }
    }

    // Returns once a batch after `seen` has started, or after worker_spin_us().
    void poll_for_batch(uint64_t seen) {
        const auto spin = std::chrono::microseconds(spin_us.load(std::memory_order_relaxed));
        if (spin.count() <= 0) return;
        const auto give_up = std::chrono::steady_clock::now() + spin;
        polling_.fetch_add(1, std::memory_order_relaxed);
        do {
            for (int k = 0; k < 64 && batch_.load(std::memory_order_acquire) == seen; ++k) cpu_relax();
        } while (batch_.load(std::memory_order_acquire) == seen && std::chrono::steady_clock::now() < give_up);
        polling_.fetch_sub(1, std::memory_order_relaxed);
    }

    std::mutex turn_;   // held by the caller whose batch the pool runs
    std::mutex mutex_;  // guards what follows
    std::condition_variable wake_, done_;
    int started_ = 0;
    std::atomic<uint64_t> batch_{0};  // written under the mutex; polled without it
    const std::function<void(int)>* task_ = nullptr;
    int count_ = 0, next_ = 0;
    std::atomic<int> running_{0};  // read without the mutex only by the caller's spin
    std::atomic<int> polling_{0};  // threads in poll_for_batch()
    bool open_ = false;  // whether threads may still take a task of this batch
};

std::atomic<WorkerPool*> the_pool{nullptr};

WorkerPool& pool() {
    WorkerPool* p = the_pool.load(std::memory_order_acquire);
    if (p) return *p;
#ifndef _WIN32
    // fork() copies the pool but none of its threads: the child starts a pool
    // of its own (the parent's, perhaps with a mutex held, is left alone).
    static std::once_flag atfork_once;
    std::call_once(atfork_once, [] {
        pthread_atfork(nullptr, nullptr, [] { the_pool.store(nullptr, std::memory_order_release); });
    });
#endif
    WorkerPool* fresh = new WorkerPool;
    if (the_pool.compare_exchange_strong(p, fresh, std::memory_order_acq_rel)) return *fresh;
    delete fresh;  // another thread installed one first
    return *p;
}

}  // namespace

void set_worker_spin_us(int64_t microseconds) { spin_us.store(std::max<int64_t>(0, microseconds)); }
int64_t worker_spin_us() { return spin_us.load(); }

bool workers_polling() {
    const WorkerPool* p = the_pool.load(std::memory_order_acquire);
    return p && p->polling();
}

void run_on_workers(int count, const std::function<void(int)>& task) {
    if (count > 1 && pool().try_run(count, task)) return;
    run_below_gap(task);
}

}  // namespace ffmip
