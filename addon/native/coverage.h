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
#include <limits>
#include <vector>

#include "vec2.h"

namespace ffmip {

// ---- Segment walk ----------------------------------------------------------

// Calls piece(i, j, a, b) for each part a->b of the segment p->q that lies in
// one grid cell [i, i+1] x [j, j+1], in order from p to q, each part's a the
// previous part's b (the same point, bit for bit). Zero-length parts can occur
// where the segment touches a grid line; they carry no area.
// Always inlined: this header is compiled for the baseline, and an out-of-line
// copy could not inline a kernel's piece (an AVX2 function: isa_begin.h), which
// the walk then called through memory for every part.
template <class Piece>
#if defined(__GNUC__) || defined(__clang__)
__attribute__((always_inline))
#endif
inline void walk_segment(Vec2 p, Vec2 q, Piece&& piece) {
    int i = static_cast<int>(std::floor(p.x)), j = static_cast<int>(std::floor(p.y));
    const int i_end = static_cast<int>(std::floor(q.x)), j_end = static_cast<int>(std::floor(q.y));
    int crossings = std::abs(i_end - i) + std::abs(j_end - j);
    Vec2 a = p;
    // A segment in one cell, as many of FFM's collapsed midlines and of the
    // tables' short edges are, is its one piece: no crossing parameters and
    // their four divisions.
    if (crossings > 0) {
        const double dx = q.x - p.x, dy = q.y - p.y;
        const int si = dx > 0 ? 1 : -1, sj = dy > 0 ? 1 : -1;
        constexpr double inf = std::numeric_limits<double>::infinity();
        // Parameter t of the next vertical and horizontal grid-line crossing.
        double tx = dx != 0 ? ((dx > 0 ? i + 1 : i) - p.x) / dx : inf;
        double ty = dy != 0 ? ((dy > 0 ? j + 1 : j) - p.y) / dy : inf;
        const double step_x = dx != 0 ? 1.0 / std::fabs(dx) : inf;
        const double step_y = dy != 0 ? 1.0 / std::fabs(dy) : inf;
        while (crossings-- > 0) {
            const bool cross_x = tx <= ty;
            const double t = std::min(cross_x ? tx : ty, 1.0);
            const Vec2 b{p.x + dx * t, p.y + dy * t};
            piece(i, j, a, b);
            a = b;
            if (cross_x) {
                i += si;
                tx += step_x;
            } else {
                j += sj;
                ty += step_y;
            }
        }
    }
    piece(i, j, a, q);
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
