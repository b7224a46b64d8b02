// Exact area coverage of polygons over a unit texel grid.
//
// Three exact modes share this: table generation (triangles over the window),
// ffm_exact (the unsnapped quad over its window) and the reference (the quad
// over level 0, through the row sums). All rest on one walk that splits a
// segment where it crosses the grid lines, so their cost follows the
// perimeter in texels.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "simd.h"
#include "vec2.h"

namespace ffmip {

// ---- Segment walk ----------------------------------------------------------

// A segment p -> q set up for the walk: the cell (i, j) of p, the grid lines
// crossed to reach q's cell, and, where it crosses any, the parameter t along
// the segment of its next vertical and horizontal crossing (tx, ty) and how far
// apart those crossings are (step_x, step_y; infinite where it crosses none).
struct SegmentWalk {
    Vec2 p, q;
    int i, j, crossings;
    double dx, dy, tx, ty, step_x, step_y;
};

// The set-up of segment p -> q. A segment in one cell, as many of FFM's
// collapsed midlines and of the tables' short edges are, is its one piece: its
// crossing parameters and their four divisions are not computed (nor read).
// Always inlined, as walk (below).
FFMIP_LANES_INLINE SegmentWalk set_up_segment(Vec2 p, Vec2 q) {
    SegmentWalk s;
    s.p = p, s.q = q;
    s.i = static_cast<int>(std::floor(p.x)), s.j = static_cast<int>(std::floor(p.y));
    const int i_end = static_cast<int>(std::floor(q.x)), j_end = static_cast<int>(std::floor(q.y));
    s.crossings = std::abs(i_end - s.i) + std::abs(j_end - s.j);
    s.dx = q.x - p.x, s.dy = q.y - p.y;
    if (s.crossings > 0) {
        constexpr double inf = std::numeric_limits<double>::infinity();
        s.tx = s.dx != 0 ? ((s.dx > 0 ? s.i + 1 : s.i) - p.x) / s.dx : inf;
        s.ty = s.dy != 0 ? ((s.dy > 0 ? s.j + 1 : s.j) - p.y) / s.dy : inf;
        s.step_x = s.dx != 0 ? 1.0 / std::fabs(s.dx) : inf;
        s.step_y = s.dy != 0 ? 1.0 / std::fabs(s.dy) : inf;
    }
    return s;
}

// The set-ups of the n <= 4 edges v[k] -> v[(k + 1) % n] of a loop, edge k in
// lane k of each array: stored as the lanes compute them (below), not
// scattered one edge at a time.
struct LoopWalk {
    static constexpr int kLanes = 8;  // the widest kernel copy's simd::kDoubleLanes, and at least 4
    double px[kLanes], py[kLanes], qx[kLanes], qy[kLanes], dx[kLanes], dy[kLanes];
    double tx[kLanes], ty[kLanes], step_x[kLanes], step_y[kLanes];
    int32_t i[kLanes], j[kLanes], crossings[kLanes];

    // Edge k's set-up, as set_up_segment gives it.
    FFMIP_LANES_INLINE SegmentWalk edge(int k) const {
        return {{px[k], py[k]}, {qx[k], qy[k]}, i[k], j[k], crossings[k], dx[k], dy[k], tx[k], ty[k], step_x[k], step_y[k]};
    }
};

// Sets up the n <= 4 edges of loop v into w, their floors and divisions in
// lanes of N edges (simd.h), each lane's arithmetic set_up_segment's, so each
// edge is split into the same pieces to the bit. Always inlined: the lanes
// then take the calling kernel's instructions (a baseline copy of this
// header's code could not).
template <int N>
FFMIP_LANES_INLINE void set_up_loop(const Vec2* v, int n, LoopWalk& w) {
    static_assert(N <= LoopWalk::kLanes);
    using V = simd::Vec<double, N>;
    using I = simd::Vec<int32_t, N>;
    constexpr double inf = std::numeric_limits<double>::infinity();
    for (int k0 = 0; k0 < n; k0 += N) {
        double px[N], py[N], qx[N], qy[N];
        for (int m = 0; m < N; ++m) {
            const int k = std::min(k0 + m, n - 1);  // lanes past the last edge repeat it
            const int k1 = k + 1 < n ? k + 1 : 0;
            px[m] = v[k].x, py[m] = v[k].y, qx[m] = v[k1].x, qy[m] = v[k1].y;
        }
        const V p_x = simd::load<N>(px), p_y = simd::load<N>(py), q_x = simd::load<N>(qx), q_y = simd::load<N>(qy);
        const V fpx = simd::floor<N>(p_x), fpy = simd::floor<N>(p_y);
        const V fqx = simd::floor<N>(q_x), fqy = simd::floor<N>(q_y);
        const V dx = q_x - p_x, dy = q_y - p_y;
        const V zero = simd::splat<N>(0.0), one = simd::splat<N>(1.0), infs = simd::splat<N>(inf);
        // (dx > 0 ? i + 1 : i) - p.x over dx: i + 1 is exact in double (|i| <= 2^28).
        const V tx = simd::select<N>(dx != zero, (simd::select<N>(dx > zero, fpx + one, fpx) - p_x) / dx, infs);
        const V ty = simd::select<N>(dy != zero, (simd::select<N>(dy > zero, fpy + one, fpy) - p_y) / dy, infs);
        const V step_x = simd::select<N>(dx != zero, one / simd::abs<N>(dx), infs);
        const V step_y = simd::select<N>(dy != zero, one / simd::abs<N>(dy), infs);
        // Cells and crossings are whole numbers below 2^30: exact in double,
        // and converted to int as static_cast does.
        const V crossings = simd::abs<N>(fqx - fpx) + simd::abs<N>(fqy - fpy);
        simd::store<N>(w.px + k0, p_x), simd::store<N>(w.py + k0, p_y);
        simd::store<N>(w.qx + k0, q_x), simd::store<N>(w.qy + k0, q_y);
        simd::store<N>(w.dx + k0, dx), simd::store<N>(w.dy + k0, dy);
        simd::store<N>(w.tx + k0, tx), simd::store<N>(w.ty + k0, ty);
        simd::store<N>(w.step_x + k0, step_x), simd::store<N>(w.step_y + k0, step_y);
        simd::store<N>(w.i + k0, __builtin_convertvector(fpx, I));
        simd::store<N>(w.j + k0, __builtin_convertvector(fpy, I));
        simd::store<N>(w.crossings + k0, __builtin_convertvector(crossings, I));
    }
}

// Calls piece(i, j, a, b) for each part a->b of segment s that lies in one
// grid cell [i, i+1] x [j, j+1], in order from p to q, each part's a the
// previous part's b (the same point, bit for bit). Zero-length parts can occur
// where the segment touches a grid line; they carry no area.
// Always inlined: this header is compiled for the baseline, and an out-of-line
// copy could not inline a kernel's piece (an AVX2 function: isa_begin.h), which
// the walk then called through memory for every part. (Nor can the walk force
// a kernel's piece inline into itself, as always_inline would: a kernel whose
// piece must inline at both calls below flattens itself.)
template <class Piece>
FFMIP_LANES_INLINE void walk(const SegmentWalk& s, Piece&& piece) {
    int i = s.i, j = s.j;
    Vec2 a = s.p;
    if (s.crossings > 0) {
        const int si = s.dx > 0 ? 1 : -1, sj = s.dy > 0 ? 1 : -1;
        double tx = s.tx, ty = s.ty;
        for (int c = s.crossings; c > 0; --c) {
            const bool cross_x = tx <= ty;
            const double t = std::min(cross_x ? tx : ty, 1.0);
            const Vec2 b{s.p.x + s.dx * t, s.p.y + s.dy * t};
            piece(i, j, a, b);
            a = b;
            if (cross_x) {
                i += si;
                tx += s.step_x;
            } else {
                j += sj;
                ty += s.step_y;
            }
        }
    }
    piece(i, j, a, s.q);
}

// walk over segment p -> q.
template <class Piece>
FFMIP_LANES_INLINE void walk_segment(Vec2 p, Vec2 q, Piece&& piece) {
    walk(set_up_segment(p, q), piece);
}

// Twice the signed area, taken about the first vertex: far from the origin the
// absolute shoelace terms would cancel away a small polygon's area.
inline double signed_area2(const Vec2* v, int n) {
    double a2 = 0;
    for (int k = 1; k + 1 < n; ++k) a2 += cross(v[k] - v[0], v[k + 1] - v[0]);
    return a2;
}

inline double polygon_area(const Vec2* v, int n) { return 0.5 * std::fabs(signed_area2(v, n)); }

// ---- Coverage accumulation ---------------------------------------------------

// Coverage of closed polygons over a w x h window of cells whose lower-left
// cell is (x0, y0). Each edge part adds its signed height to the cell it lies
// in, split by where it sits in the cell, and the row's running sum turns that
// into the area covered (the signed-area accumulation of font rasterisers).
// Parts left of the window still add their full height; parts right of it add
// nothing. Cell values end in [0, 1] (fraction of the cell covered).
class CoverageGrid {
  public:
    CoverageGrid(int x0, int y0, int w, int h) : x0_(x0), y0_(y0), w_(w), h_(h) {
        // Windows up to kInline accumulators live in the object: that is every
        // table and every ffm_exact window below the top level ((a + 1) (b + 1)
        // cells, 102 accumulators at most), so no pixel pays for a heap or
        // thread-local buffer's look-up and fill.
        const size_t n = static_cast<size_t>(w + 1) * h;
        if (n > kInline) {
            heap_.resize(n);
            acc_ = heap_.data();
        }
        std::fill_n(acc_, n, 0.0);
    }
    CoverageGrid(const CoverageGrid&) = delete;
    CoverageGrid& operator=(const CoverageGrid&) = delete;

    // Adds a closed polygon of n vertices; orientation does not matter.
    void add_polygon(const Vec2* v, int n) { add_polygon(v, n, signed_area2(v, n)); }
    // The same, for a polygon whose signed_area2(v, n) is area2, known already.
    void add_polygon(const Vec2* v, int n, double area2) {
        // A counter-clockwise loop accumulates negative coverage with this rule.
        const double sign = area2 > 0 ? -1.0 : 1.0;
        for (int k = 0; k < n; ++k) add_edge(v[k], v[(k + 1) % n], sign);
    }

    // Turns the accumulated edge heights into per-cell coverage (call once).
    void finish() {
        for (int r = 0; r < h_; ++r) {
            double run = 0;
            double* row = &acc_[static_cast<size_t>(r) * (w_ + 1)];
            for (int c = 0; c < w_; ++c) {
                run += row[c];
                row[c] = std::clamp(run, 0.0, 1.0);
            }
        }
    }
    // Coverage of window cell (c, r) after finish().
    double coverage(int c, int r) const { return acc_[static_cast<size_t>(r) * (w_ + 1) + c]; }

  private:
    void add_edge(Vec2 p, Vec2 q, double sign) {
        walk_segment(p, q, [&](int i, int j, Vec2 a, Vec2 b) {
            const int r = j - y0_;
            if (r < 0 || r >= h_) return;
            const double dy = (b.y - a.y) * sign;
            if (dy == 0) return;
            double* row = &acc_[static_cast<size_t>(r) * (w_ + 1)];
            const int c = i - x0_;
            if (c < 0) {
                row[0] += dy;
            } else if (c < w_) {
                const double f = std::clamp(0.5 * (a.x + b.x) - i, 0.0, 1.0);
                row[c] += dy * (1.0 - f);
                row[c + 1] += dy * f;
            }
        });
    }

    static constexpr size_t kInline = 128;
    int x0_, y0_, w_, h_;
    double inline_[kInline];
    std::vector<double> heap_;
    double* acc_ = inline_;  // (w + 1) x h: a spare column takes what runs off the right
};

// ---- Quad regions --------------------------------------------------------------

// The region a quad stands for, as at most two simple loops counted with
// positive area each: the quad itself when it is simple (convex or not), and
// its two lobes, split where the edges cross, when it is a bow-tie. Its area
// is the same for any starting corner and either orientation.
struct QuadRegion {
    int loops = 0;
    int count[2] = {0, 0};
    Vec2 v[2][4];
    double area2[2] = {0, 0};  // each loop's signed_area2
    double area = 0;           // total, positive

    // No area to integrate: none, or less than 1e-9 of the squared extent. The
    // exact integral is a sum of edge terms as large as the extent squared;
    // divided by a sliver's area, their rounding (1e-16 each) would show in the
    // mean, while the mean along the edges, its limit, is then as close.
    bool empty(double extent) const { return !(area > 1e-9 * extent * extent); }
};

// Point where segments a-b and c-d cross properly (interiors), if they do.
inline bool segments_cross(Vec2 a, Vec2 b, Vec2 c, Vec2 d, Vec2& x) {
    const Vec2 r = b - a, s = d - c;
    const double den = cross(r, s);
    if (den == 0) return false;
    const double t = cross(c - a, s) / den, u = cross(c - a, r) / den;
    if (!(t > 0 && t < 1 && u > 0 && u < 1)) return false;
    x = a + r * t;
    return true;
}



inline QuadRegion quad_region(const Quad& q) {
    QuadRegion r;
    const Vec2* p = q.p;
    Vec2 x;
    if (segments_cross(p[1], p[2], p[3], p[0], x)) {
        r.loops = 2;
        r.count[0] = r.count[1] = 3;
        r.v[0][0] = p[0], r.v[0][1] = p[1], r.v[0][2] = x;
        r.v[1][0] = x, r.v[1][1] = p[2], r.v[1][2] = p[3];
    } else if (segments_cross(p[0], p[1], p[2], p[3], x)) {
        r.loops = 2;
        r.count[0] = r.count[1] = 3;
        r.v[0][0] = p[1], r.v[0][1] = p[2], r.v[0][2] = x;
        r.v[1][0] = x, r.v[1][1] = p[3], r.v[1][2] = p[0];
    } else {
        r.loops = 1;
        r.count[0] = 4;
        for (int k = 0; k < 4; ++k) r.v[0][k] = p[k];
    }
    // polygon_area of each loop, from its signed area kept for add_polygon.
    for (int l = 0; l < r.loops; ++l) {
        r.area2[l] = signed_area2(r.v[l], r.count[l]);
        r.area += 0.5 * std::fabs(r.area2[l]);
    }
    return r;
}

}  // namespace ffmip
