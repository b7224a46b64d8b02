// Lane-wise vectors for the kernels' block code (GCC and Clang vector
// extensions): a Vec<T, N> holds one value of each of N pixels, and every
// operation on it is the scalar operation applied to each lane, so a block of
// pixels gets the bits that the same scalar code gives each pixel alone. The
// compiler lowers a vector to the widest registers of the kernel copy it is
// compiled into (isa.h), the same bits in each.
//
// The helpers are always inlined, so they take the instruction set of the
// kernel that calls them (this header is included before isa_begin.h); the
// lane loops compile to single vector instructions (floor to roundpd, which
// takes the kernels' -fno-trapping-math: CMakeLists.txt) at -O3.
//
// Adding a helper: write it with the vector operators (`b < a ? b : a`),
// which GCC lowers to one instruction per register. Where the extensions
// have no operator (floor, fabs), write a lane loop that the vectorizer turns
// into one instruction, or the bit operation itself, as floor and abs below,
// and read the AVX2 copy's assembly to check that it did.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>

#if !defined(__GNUC__) && !defined(__clang__)
#error "simd.h needs GCC's or Clang's vector extensions"
#endif

#define FFMIP_LANES_INLINE inline __attribute__((always_inline))
// The same for a lambda, after its parameter list: the body of a loop that a
// walk calls from more than one place, which GCC would otherwise leave a call.
#define FFMIP_LANES_INLINE_ATTR __attribute__((always_inline))

namespace ffmip::simd {

// Doubles in one register of the kernel copy being compiled (isa.h): block
// code takes vectors of this width, which each set runs natively (GCC's
// lowering of a wider vector splits selects and lane loops into scalars).
#if defined(FFMIP_ISA_AVX512)
constexpr int kDoubleLanes = 8;
#elif defined(FFMIP_ISA_AVX2)
constexpr int kDoubleLanes = 4;
#else
constexpr int kDoubleLanes = 2;
#endif

template <class T, int N>
struct VecOf {
    typedef T type __attribute__((vector_size(sizeof(T) * N)));
};
// N lanes of T (N a power of two).
template <class T, int N>
using Vec = typename VecOf<T, N>::type;
// A comparison's result: all bits set in lanes where it holds, zero elsewhere.
template <int N>
using Mask = Vec<int64_t, N>;

// N values from p (any alignment).
template <int N, class T>
FFMIP_LANES_INLINE Vec<T, N> load(const T* p) {
    Vec<T, N> v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
template <int N, class T>
FFMIP_LANES_INLINE void store(T* p, const Vec<T, N>& v) {
    std::memcpy(p, &v, sizeof v);
}
template <int N, class T>
FFMIP_LANES_INLINE Vec<T, N> splat(T x) {
    Vec<T, N> v;
    for (int i = 0; i < N; ++i) v[i] = x;
    return v;
}

// m ? a : b per lane.
template <int N>
FFMIP_LANES_INLINE Vec<double, N> select(const Mask<N>& m, const Vec<double, N>& a, const Vec<double, N>& b) {
    return m ? a : b;
}
// std::floor per lane.
template <int N>
FFMIP_LANES_INLINE Vec<double, N> floor(const Vec<double, N>& v) {
    double t[N];
    std::memcpy(t, &v, sizeof t);
    for (int i = 0; i < N; ++i) t[i] = std::floor(t[i]);
    return load<N>(t);
}
// std::min(a, b) and std::max(a, b) per lane: b where b < a (b > a), else a,
// so NaNs and signed zeros come out as the scalar std::min and std::max give them.
template <int N>
FFMIP_LANES_INLINE Vec<double, N> min(const Vec<double, N>& a, const Vec<double, N>& b) {
    return b < a ? b : a;
}
template <int N>
FFMIP_LANES_INLINE Vec<double, N> max(const Vec<double, N>& a, const Vec<double, N>& b) {
    return a < b ? b : a;
}
// std::fabs per lane: the sign bit cleared.
template <int N>
FFMIP_LANES_INLINE Vec<double, N> abs(const Vec<double, N>& v) {
    return (Vec<double, N>)((Mask<N>)v & ~(Mask<N>)splat<N>(-0.0));
}
namespace detail {
// Round d of transpose(): rows i and i + d (i without bit d) exchange their
// elements j + d and j (j without bit d): after the rounds d = 1, 2, 4, ...
// element j of row i has come from element i of row j.
constexpr int low_row_index(int n, int d, int j) { return (j & d) ? n + j - d : j; }
constexpr int high_row_index(int n, int d, int j) { return (j & d) ? n + j : j + d; }
template <int N, int D, class T, int... J>
FFMIP_LANES_INLINE void transpose_rounds(Vec<T, N>* r, std::integer_sequence<int, J...> j) {
    for (int i = 0; i < N; ++i) {
        if (i & D) continue;
        const Vec<T, N> a = r[i], b = r[i + D];
        r[i] = __builtin_shufflevector(a, b, low_row_index(N, D, J)...);
        r[i + D] = __builtin_shufflevector(a, b, high_row_index(N, D, J)...);
    }
    if constexpr (2 * D < N) transpose_rounds<N, 2 * D, T>(r, j);
}
}  // namespace detail

// Transposes the N x N matrix whose rows are r[0..N) in place: r[i][j] and
// r[j][i] trade places (log2 N rounds of N two-register shuffles, each an
// unpack or a permute): N pixels' values to one value of N pixels a vector,
// or back.
template <int N, class T>
FFMIP_LANES_INLINE void transpose(Vec<T, N>* r) {
    if constexpr (N == 4 && sizeof(T) == 4) {
        // Four 32-bit lanes (one 128-bit register): the rounds' element
        // exchanges take two instructions each there, the classic interleaves
        // one (punpck{l,h}dq, then punpck{l,h}qdq), eight in all.
        const Vec<T, 4> t0 = __builtin_shufflevector(r[0], r[1], 0, 4, 1, 5);
        const Vec<T, 4> t1 = __builtin_shufflevector(r[0], r[1], 2, 6, 3, 7);
        const Vec<T, 4> t2 = __builtin_shufflevector(r[2], r[3], 0, 4, 1, 5);
        const Vec<T, 4> t3 = __builtin_shufflevector(r[2], r[3], 2, 6, 3, 7);
        r[0] = __builtin_shufflevector(t0, t2, 0, 1, 4, 5), r[1] = __builtin_shufflevector(t0, t2, 2, 3, 6, 7);
        r[2] = __builtin_shufflevector(t1, t3, 0, 1, 4, 5), r[3] = __builtin_shufflevector(t1, t3, 2, 3, 6, 7);
    } else if constexpr (N > 1) {
        detail::transpose_rounds<N, 1, T>(r, std::make_integer_sequence<int, N>{});
    }
}

// Whether any lane of m is set.
template <int N>
FFMIP_LANES_INLINE bool any(const Mask<N>& m) {
    int64_t r = 0;
    for (int i = 0; i < N; ++i) r |= m[i];
    return r != 0;
}

}  // namespace ffmip::simd
