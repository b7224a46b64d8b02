// Small 2-D value types for texture-space geometry.
//
// All footprint geometry is carried in double precision: UV coordinates far from
// the origin (u = 1e4 under repeat wrap) would lose whole texels in float.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "simd.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace ffmip {

struct Vec2 {
    double x = 0.0, y = 0.0;

    Vec2() = default;
    constexpr Vec2(double x_, double y_) : x(x_), y(y_) {}

    Vec2 operator+(Vec2 o) const { return {x + o.x, y + o.y}; }
    Vec2 operator-(Vec2 o) const { return {x - o.x, y - o.y}; }
    Vec2 operator*(double s) const { return {x * s, y * s}; }
    bool operator==(Vec2 o) const { return x == o.x && y == o.y; }
};

inline double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double length(Vec2 a) { return std::sqrt(dot(a, a)); }
inline Vec2 lerp(Vec2 a, Vec2 b, double t) { return a + (b - a) * t; }

// Lexicographic order of points (x, then y): what choices that must not depend
// on corner labels sort by.
inline bool lex_less(Vec2 a, Vec2 b) { return a.x != b.x ? a.x < b.x : a.y < b.y; }
// The segment a-b with its ends in that order.
inline void sort_ends(Vec2& a, Vec2& b) {
    if (lex_less(b, a)) std::swap(a, b);
}
// Lexicographic order of segments a1-a2 and b1-b2, by their sorted ends.
inline bool segment_less(Vec2 a1, Vec2 a2, Vec2 b1, Vec2 b2) {
    sort_ends(a1, a2), sort_ends(b1, b2);
    return a1 == b1 ? lex_less(a2, b2) : lex_less(a1, b1);
}

struct Box {
    double lo_x, lo_y, hi_x, hi_y;
    double extent() const { return std::max(hi_x - lo_x, hi_y - lo_y); }  // longer side
};

// A pixel footprint: four texture-space corners in order around the pixel,
// either orientation, any starting corner.
struct Quad {
    Vec2 p[4];

    // The corners' bounding box.
    Box bounds() const {
#if defined(__SSE2__)
        // Each corner's (u, v) as one vector: minima and maxima of pairs
        // instead of one per coordinate.
        const __m128d c0 = _mm_loadu_pd(&p[0].x), c1 = _mm_loadu_pd(&p[1].x);
        const __m128d c2 = _mm_loadu_pd(&p[2].x), c3 = _mm_loadu_pd(&p[3].x);
        const __m128d lo = _mm_min_pd(_mm_min_pd(c0, c1), _mm_min_pd(c2, c3));
        const __m128d hi = _mm_max_pd(_mm_max_pd(c0, c1), _mm_max_pd(c2, c3));
        Box b;
        _mm_storel_pd(&b.lo_x, lo), _mm_storeh_pd(&b.lo_y, lo);
        _mm_storel_pd(&b.hi_x, hi), _mm_storeh_pd(&b.hi_y, hi);
#else
        Box b{p[0].x, p[0].y, p[0].x, p[0].y};
        for (const Vec2& c : p) {
            b.lo_x = std::min(b.lo_x, c.x), b.hi_x = std::max(b.hi_x, c.x);
            b.lo_y = std::min(b.lo_y, c.y), b.hi_y = std::max(b.hi_y, c.y);
        }
#endif
        return b;
    }
    Quad scaled(double sx, double sy) const {
        Quad q;
        for (int k = 0; k < 4; ++k) q.p[k] = {p[k].x * sx, p[k].y * sy};
        return q;
    }
};

// The same quad with its corners relabelled canonically: of the eight
// labellings (four starting corners, two orientations), the one whose corner
// sequence is lexicographically smallest (x, then y). Any labelling of a quad
// gives the same result, so a computation on it is bit-identical for all.
inline Quad canonical(const Quad& q) {
    auto corner = [&](int start, int dir, int k) { return q.p[(start + dir * k + 8) % 4]; };
    auto relabelled = [&](int start, int dir) {
        Quad r;
        for (int k = 0; k < 4; ++k) r.p[k] = corner(start, dir, k);
        return r;
    };
    // Where one corner is smaller than the other three and its neighbours
    // differ, the smallest sequence starts there and goes on to the smaller
    // neighbour: six comparisons instead of the search below, and the same
    // labelling.
    int s = 0;
    for (int k = 1; k < 4; ++k)
        if (lex_less(q.p[k], q.p[s])) s = k;
    const Vec2 next = q.p[(s + 1) % 4], prev = q.p[(s + 3) % 4];
    if (lex_less(q.p[s], next) && lex_less(q.p[s], prev) && lex_less(q.p[s], q.p[(s + 2) % 4])) {
        if (lex_less(next, prev)) return relabelled(s, 1);
        if (lex_less(prev, next)) return relabelled(s, -1);
    }
    int best_start = 0, best_dir = 1;
    for (int start = 0; start < 4; ++start)
        for (int dir = -1; dir <= 1; dir += 2)
            for (int k = 0; k < 4; ++k) {
                const Vec2 c = corner(start, dir, k), b = corner(best_start, best_dir, k);
                if (lex_less(c, b)) {
                    best_start = start, best_dir = dir;
                    break;
                }
                if (lex_less(b, c)) break;
            }
    return relabelled(best_start, best_dir);
}

// canonical()'s fast path for N quads at once (lanes; corner k of lane i at
// x[k][i], y[k][i], none NaN): per lane, start + 4 dir where canonical(q) is
// the labelling whose corner k is q.p[(start + (dir ? -k : k)) mod 4] by that
// path, -1 where canonical() must search (a tie: the smallest corner not
// strictly smallest, or its neighbours equal). The same tests as the scalar
// path, on all four candidate starts: at most one corner is strictly smaller
// than the other three, and that one is the scalar path's minimum.
template <int N>
FFMIP_LANES_INLINE simd::Vec<int64_t, N> canonical_start(const simd::Vec<double, N> x[4],
                                                         const simd::Vec<double, N> y[4]) {
    simd::Mask<N> less[4][4];  // less[a][b]: lex_less(corner a, corner b)
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b)
            if (a != b) less[a][b] = (x[a] < x[b]) | ((x[a] == x[b]) & (y[a] < y[b]));
    simd::Vec<int64_t, N> code = simd::splat<N>(int64_t{-1});
    for (int s = 0; s < 4; ++s) {
        const int next = (s + 1) % 4, opposite = (s + 2) % 4, prev = (s + 3) % 4;
        const simd::Mask<N> smallest = less[s][next] & less[s][prev] & less[s][opposite];
        code = (smallest & less[next][prev]) ? simd::splat<N>(int64_t{s}) : code;
        code = (smallest & less[prev][next]) ? simd::splat<N>(int64_t{s + 4}) : code;
    }
    return code;
}

// a, b in ascending order: T double or simd.h lanes of doubles (a lane-wise
// select). Where a > b fails (equal, NaN) nothing moves.
template <class T>
FFMIP_LANES_INLINE void order(T& a, T& b) {
    const auto swap = a > b;
    const T lo = swap ? b : a;
    b = swap ? a : b;
    a = lo;
}

// The mean of four values summed in sorted order, the same bits for any order
// of them (a sorting network; T as for order()).
template <class T>
FFMIP_LANES_INLINE T mean4(T a, T b, T c, T d) {
    order(a, b), order(c, d), order(a, c), order(b, d), order(b, c);
    return ((a + b) + (c + d)) * 0.25;
}

// The mean of the corners, summed in sorted order on each axis so that it is
// bit-identical for any starting corner or orientation (the pixel centre's
// stand-in and the reference's anchor must not depend on labels).
inline Vec2 corner_mean(const Quad& q) {
    return {mean4(q.p[0].x, q.p[1].x, q.p[2].x, q.p[3].x), mean4(q.p[0].y, q.p[1].y, q.p[2].y, q.p[3].y)};
}

}  // namespace ffmip
