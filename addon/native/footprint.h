// One pixel's footprint, prepared once for every filter: corners shifted by
// whole periods on repeat and mirror axes and put in a canonical labelling;
// its centre and derivative vectors on demand.
#pragma once

#include <algorithm>
#include <cmath>

#include "isa.h"
#include "mipmap.h"
#include "simd.h"
#include "vec2.h"

namespace ffmip::FFMIP_ISA_NS {

struct Footprint {
    // UV corners, shifted by whole periods on repeat and mirror axes, in
    // vec2.h's canonical labelling: every labelling of the same four corners
    // gives the same bits here, so no filter's result depends on the labels.
    Quad uv;

    // Derivative vectors in UV per pixel (paper eq 6): the mean of each pair of
    // opposite edges. Swapped or negated by a change of starting corner or
    // orientation, which leaves every length and area below unchanged.
    // Computed on call, as is the centre: FFM's table path needs neither.
    Vec2 r1() const { return ((uv.p[1] - uv.p[0]) + (uv.p[2] - uv.p[3])) * 0.5; }
    Vec2 r2() const { return ((uv.p[3] - uv.p[0]) + (uv.p[2] - uv.p[1])) * 0.5; }

    // The pixel centre in UV: where the diagonals cross (exact under a
    // projective map); the corner mean stands in where they do not cross.
    // Crossing test on numerators, so only a crossing costs a division.
    // Diagonals parallel to within rounding (|sin| <= 1e-12: a collinear quad's
    // cross product is rounding, whose sign and size hang on the labels) do
    // not cross; the test's terms change at most sign under relabelling.
    Vec2 center() const {
        const Vec2* p = uv.p;
        const Vec2 d1 = p[2] - p[0], d2 = p[3] - p[1], e = p[1] - p[0];
        const double den = cross(d1, d2), tn = cross(e, d2), sn = cross(e, d1);
        const bool parallel = den * den <= 1e-24 * (dot(d1, d1) * dot(d2, d2));
        const bool crosses = !parallel && (den > 0 ? (tn > 0 && tn < den && sn > 0 && sn < den)
                                                   : (tn < 0 && tn > den && sn < 0 && sn > den));
        return crosses ? p[0] + d1 * (tn / den) : corner_mean(uv);
    }
};

// The whole periods (in UV) to take off an axis whose lowest point is at lo:
// 1 a period under Repeat, 2 under Mirror (a texture and its mirror image),
// none under the other wraps. Exact: floor, halving and doubling round nothing.
inline double period_shift(double lo, Wrap wrap) {
    switch (wrap) {
        case Wrap::Repeat: return std::floor(lo);
        case Wrap::Mirror: return 2 * std::floor(0.5 * lo);
        case Wrap::Clamp:
        case Wrap::Black: break;
    }
    return 0.0;
}

// p less whole periods on each axis that repeats (repeat, mirror), into
// [0, 1) ([0, 2) under mirror) but for rounding: the same point to a filter
// that reads through the wrap. A large footprint's centre lies periods away
// from its lowest corner, where make_footprints' shift leaves it.
inline Vec2 period_reduced(const MipMap& mip, Vec2 p) {
    return {p.x - period_shift(p.x, mip.wrap_u()), p.y - period_shift(p.y, mip.wrap_v())};
}

// period_shift on N lanes.
template <int N>
FFMIP_LANES_INLINE simd::Vec<double, N> period_shift(const simd::Vec<double, N>& lo, Wrap wrap) {
    switch (wrap) {
        case Wrap::Repeat: return simd::floor<N>(lo);
        case Wrap::Mirror: return 2 * simd::floor<N>(0.5 * lo);
        case Wrap::Clamp:
        case Wrap::Black: break;
    }
    return simd::splat<N>(0.0);
}

// The corners of N quads, structure of arrays: lane i of x[k] and y[k] holds
// corner k of quad i.
template <int N>
struct QuadLanes {
    simd::Vec<double, N> x[4], y[4];
};

// Coordinate c of a quad as it lies in memory (corner c / 2, u where c is
// even, else v), in lanes.
template <int N>
FFMIP_LANES_INLINE simd::Vec<double, N>& coordinate(QuadLanes<N>& q, int c) {
    return c & 1 ? q.y[c / 2] : q.x[c / 2];
}

// Quads i < count (count in [1, N]) from quads + 8 i, 8 doubles each as a Quad
// (and so a Footprint) holds them; the lanes beyond repeat the last one. N
// coordinates of N quads at a time, loaded per quad and transposed.
template <int N>
FFMIP_LANES_INLINE QuadLanes<N> load_quads(const double* quads, int count) {
    static_assert(8 % N == 0, "a quad is whole vectors");
    QuadLanes<N> q;
    for (int b = 0; b < 8; b += N) {
        simd::Vec<double, N> rows[N];
        for (int i = 0; i < N; ++i) rows[i] = simd::load<N>(quads + 8 * std::min(i, count - 1) + b);
        simd::transpose<N, double>(rows);
        for (int c = 0; c < N; ++c) coordinate(q, b + c) = rows[c];
    }
    return q;
}

// Stores quads i < count at quads + 8 i: load_quads' inverse.
template <int N>
FFMIP_LANES_INLINE void store_quads(QuadLanes<N> q, double* quads, int count) {
    for (int b = 0; b < 8; b += N) {
        simd::Vec<double, N> rows[N];
        for (int c = 0; c < N; ++c) rows[c] = coordinate(q, b + c);
        simd::transpose<N, double>(rows);
        for (int i = 0; i < count; ++i) simd::store<N>(quads + 8 * i + b, rows[i]);
    }
}

// v[k] = v[(start + k) mod 4], reversed to v[(start - k) mod 4] where
// backward, per lane: the rotation by one where bit 0 of start is set, then by
// two where bit 1 is, then corners 1 and 3 swapped where backward.
template <int N>
FFMIP_LANES_INLINE void relabel(simd::Vec<double, N>* v, const simd::Mask<N>& by_one, const simd::Mask<N>& by_two,
                                const simd::Mask<N>& backward) {
    simd::Vec<double, N> t[4];
    for (int k = 0; k < 4; ++k) t[k] = by_one ? v[(k + 1) % 4] : v[k];
    for (int k = 0; k < 4; ++k) v[k] = by_two ? t[(k + 2) % 4] : t[k];
    const simd::Vec<double, N> v1 = v[1];
    v[1] = backward ? v[3] : v1;
    v[3] = backward ? v1 : v[3];
}

// Points of N pixels in lanes.
template <int N>
struct Vec2Lanes {
    simd::Vec<double, N> x, y;
};

// Footprint::center() of N quads in lanes, the same bits in each: the same
// terms and tests, the division and the corner mean on every lane, and the
// crossing test choosing between them.
template <int N>
FFMIP_LANES_INLINE Vec2Lanes<N> centers(const QuadLanes<N>& q) {
    using D = simd::Vec<double, N>;
    const D d1x = q.x[2] - q.x[0], d1y = q.y[2] - q.y[0], d2x = q.x[3] - q.x[1], d2y = q.y[3] - q.y[1];
    const D ex = q.x[1] - q.x[0], ey = q.y[1] - q.y[0];
    const D den = d1x * d2y - d1y * d2x, tn = ex * d2y - ey * d2x, sn = ex * d1y - ey * d1x;
    const simd::Mask<N> parallel = den * den <= 1e-24 * ((d1x * d1x + d1y * d1y) * (d2x * d2x + d2y * d2y));
    const simd::Mask<N> inside_pos = (tn > 0) & (tn < den) & (sn > 0) & (sn < den);
    const simd::Mask<N> inside_neg = (tn < 0) & (tn > den) & (sn < 0) & (sn > den);
    const simd::Mask<N> crosses = ~parallel & ((den > 0) ? inside_pos : inside_neg);
    const D t = tn / den;
    const D mean_x = mean4(q.x[0], q.x[1], q.x[2], q.x[3]), mean_y = mean4(q.y[0], q.y[1], q.y[2], q.y[3]);
    return {crosses ? q.x[0] + d1x * t : mean_x, crosses ? q.y[0] + d1y * t : mean_y};
}

// Pixels whose footprints are set up together, in lanes (make_footprints
// below), by filter.cpp's run_blocks and the block plans it runs (EwaPlans is
// compiled for it in ewa.cpp): a multiple of every copy's simd::kDoubleLanes.
constexpr int kBlock = 8;
static_assert(kBlock % simd::kDoubleLanes == 0, "a block is whole lane groups");

// Fills fp[i] for quads i < count (count in [1, N]) at corners + 8 i (4
// corners, u then v each), on N lanes, the same bits in each lane as one pixel
// alone: valid[i] is false where a corner is not finite or lies beyond 2^28
// level-0 texels from the origin (uv_limit: texel indices would come close to
// overflowing int), and an invalid one's fp[i] is all zeros (block code reads
// it in a lane).
template <int N>
FFMIP_LANES_INLINE void make_footprints(const MipMap& mip, const double* corners, int count, Footprint* fp,
                                        bool* valid) {
    using D = simd::Vec<double, N>;
    QuadLanes<N> q = load_quads<N>(corners, count);
    const D limit = simd::splat<N>(mip.uv_limit());
    simd::Mask<N> within = simd::abs<N>(q.x[0]) <= limit;
    for (int k = 0; k < 4; ++k) within &= (simd::abs<N>(q.x[k]) <= limit) & (simd::abs<N>(q.y[k]) <= limit);
    // Shift by whole periods so the corners sit near [0, 1] ([0, 2] under
    // mirror): the filters then work close to the origin, where float texel
    // coordinates are exact enough. The lowest corner decides: a minimum is
    // exact, so the shift is the same for any starting corner. + 0.0 turns -0
    // into +0: lex_less holds -0 and +0 equal, and the labelling chosen
    // between such corners must not carry the sign on.
    const D lo_x = simd::min<N>(simd::min<N>(q.x[0], q.x[1]), simd::min<N>(q.x[2], q.x[3]));
    const D lo_y = simd::min<N>(simd::min<N>(q.y[0], q.y[1]), simd::min<N>(q.y[2], q.y[3]));
    const D su = period_shift<N>(lo_x, mip.wrap_u()), sv = period_shift<N>(lo_y, mip.wrap_v());
    const D zero = simd::splat<N>(0.0);
    for (int k = 0; k < 4; ++k) q.x[k] = (q.x[k] - su) + zero, q.y[k] = (q.y[k] - sv) + zero;
    // canonical()'s fast path in lanes; the lanes it leaves, ties (and NaNs,
    // which are invalid), per pixel after the store.
    const simd::Vec<int64_t, N> code = canonical_start<N>(q.x, q.y);
    QuadLanes<N> out = q;
    const simd::Mask<N> by_one = (code & 1) != 0, by_two = (code & 2) != 0, backward = (code & 4) != 0;
    relabel<N>(out.x, by_one, by_two, backward);
    relabel<N>(out.y, by_one, by_two, backward);
    static_assert(sizeof(Footprint) == 8 * sizeof(double), "a footprint is its 8 corner coordinates");
    store_quads<N>(out, &fp[0].uv.p[0].x, count);
    for (int i = 0; i < count; ++i) valid[i] = within[i] != 0;
    if (!simd::any<N>(~within | (code < 0))) return;
    for (int i = 0; i < count; ++i) {
        if (!valid[i]) {
            fp[i].uv = Quad{};
        } else if (code[i] < 0) {
            Quad shifted;
            for (int k = 0; k < 4; ++k) shifted.p[k] = {q.x[k][i], q.y[k][i]};
            fp[i].uv = canonical(shifted);
        }
    }
}

}  // namespace ffmip::FFMIP_ISA_NS
