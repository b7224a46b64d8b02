// Worker threads for parallel_for.
#include "parallel.h"

#include <system_error>
#include <thread>

namespace ffmip {

int worker_count(int threads) {
    return threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Not inlined, whatever link-time optimisation would do: the gap below must
// lie in a frame of its own, between the caller's frames and task(0)'s.
#if defined(_MSC_VER)
__declspec(noinline)
#else
__attribute__((noinline))
#endif
void run_on_workers(int count, const std::function<void(int)>& task) {
    std::vector<std::thread> threads;
    threads.reserve(count > 1 ? count - 1 : 0);
    try {
        for (int k = 1; k < count; ++k) threads.emplace_back(task, k);
    } catch (const std::system_error&) {
        // Out of threads: fewer workers share the batch (every worker's
        // chunks are open to all of them).
    }
    // 256 bytes of stack that nothing writes while the caller works: the
    // caller's per-pixel frames sit below it, what the workers read above.
    volatile char gap[256];
    gap[0] = gap[sizeof gap - 1] = 0;
    task(0);
    for (std::thread& t : threads) t.join();
}

}  // namespace ffmip
