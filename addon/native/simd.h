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
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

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
// std::fabs per lane.
template <int N>
FFMIP_LANES_INLINE Vec<double, N> abs(const Vec<double, N>& v) {
    double t[N];
    std::memcpy(t, &v, sizeof t);
    for (int i = 0; i < N; ++i) t[i] = std::fabs(t[i]);
    return load<N>(t);
}
// Whether any lane of m is set.
template <int N>
FFMIP_LANES_INLINE bool any(const Mask<N>& m) {
    int64_t r = 0;
    for (int i = 0; i < N; ++i) r |= m[i];
    return r != 0;
}

}  // namespace ffmip::simd
