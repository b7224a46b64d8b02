// Storage for the MIP levels: large arrays on transparent huge pages.
//
// Level 0 of a 4K RGBA float texture spans 256 MiB. Footprints scattered over
// it miss the TLB at nearly every read with 4 KiB pages, and on a VM a miss
// walks the guest's and the host's page tables. 2 MiB pages serve scattered
// reads from far fewer TLB entries (benchmarks/huge_pages.py measures the
// gain; footprints whose reads lie close together gain little).
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace ffmip {

// std::allocator, except that on Linux an array of 2 MiB or more is 2 MiB
// aligned, rounded up to whole 2 MiB pages and advised MADV_HUGEPAGE: the
// kernel's default THP mode ("madvise") backs only such regions with huge
// pages. The advice is a hint; where THP is off the array is as before.
template <class T>
struct HugePageAllocator {
    using value_type = T;
    static constexpr std::size_t kHugePage = std::size_t(2) << 20;

    HugePageAllocator() = default;
    template <class U>
    HugePageAllocator(const HugePageAllocator<U>&) noexcept {}

    T* allocate(std::size_t n) {
        if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
#if defined(__linux__)
        if (huge(n)) {
            const std::size_t bytes = rounded(n);
            void* p = std::aligned_alloc(kHugePage, bytes);
            if (!p) throw std::bad_alloc();
            madvise(p, bytes, MADV_HUGEPAGE);
            return static_cast<T*>(p);
        }
#endif
        return static_cast<T*>(::operator new(n * sizeof(T)));
    }

    void deallocate(T* p, std::size_t n) noexcept {
#if defined(__linux__)
        if (huge(n)) return std::free(p);
#endif
        ::operator delete(p);
    }

  private:
    static bool huge(std::size_t n) { return n * sizeof(T) >= kHugePage; }
    static std::size_t rounded(std::size_t n) { return (n * sizeof(T) + kHugePage - 1) / kHugePage * kHugePage; }
};

template <class T, class U>
bool operator==(const HugePageAllocator<T>&, const HugePageAllocator<U>&) { return true; }
template <class T, class U>
bool operator!=(const HugePageAllocator<T>&, const HugePageAllocator<U>&) { return false; }

}  // namespace ffmip
