// A lock for one-time builds (a MipMap's pyramid and row sums) that fork()
// releases. A thread of the parent that held it does not exist in the child,
// so a std::mutex it held would make the child wait forever; this lock counts
// a holder from before the latest fork as gone. The build it guards must
// therefore be safe to start again over a half-done one (each is recomputed
// whole from level 0).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

namespace ffmip {

// How many fork()s this process descends from (0 in the first process);
// counted by a pthread_atfork child handler (parallel.cpp).
uint64_t fork_generation();

class BuildLock {
  public:
    void lock() {
        const uint64_t mine = (fork_generation() << 1) | 1;
        for (;;) {
            uint64_t seen = word_.load(std::memory_order_relaxed);
            // Free, or held by a thread of an ancestor process: take it.
            if ((seen == 0 || seen != mine) && word_.compare_exchange_weak(seen, mine, std::memory_order_acquire))
                return;
            // Builds take milliseconds: waiting asleep costs the holder nothing.
            std::this_thread::sleep_for(std::chrono::microseconds(50));
        }
    }
    void unlock() { word_.store(0, std::memory_order_release); }

  private:
    std::atomic<uint64_t> word_{0};  // 0: free; else (fork generation << 1) | 1 of the holder's process
};

}  // namespace ffmip
