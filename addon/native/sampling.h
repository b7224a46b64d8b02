// Point, bilinear and trilinear sampling: the three basic modes, and the
// primitives that footprint assembly, EWA, FFM's fallbacks and the reference's
// degenerate cases build on. Inline, so every mode's batch loop compiles them
// into its own body.
#pragma once

#include <algorithm>
#include <cmath>

#include "isa.h"
#include "sample.h"
#include "log2.h"
#include "prefetch.h"
#include "simd.h"

namespace ffmip::FFMIP_ISA_NS {

// Texels per UV unit on each axis of level l: (width, height).
inline Vec2 texel_scale(const MipMap& mip, int l) {
    const Level& lv = mip.level(l);
    return {static_cast<double>(lv.width), static_cast<double>(lv.height)};
}

// The 2 x 2 texels bilinear interpolation reads at a UV point of a level: the
// lower-left one, (i0, j0), and the point's fractions tx, ty between them.
struct BilinearCell {
    int i0, j0;
    float tx, ty;
    // Whether all four lie inside the level (one unsigned compare per axis):
    // no wrap to apply.
    bool inside(const Level& lv) const {
        return static_cast<unsigned>(i0) < static_cast<unsigned>(lv.width - 1) &&
               static_cast<unsigned>(j0) < static_cast<unsigned>(lv.height - 1);
    }
};

inline BilinearCell bilinear_cell(const Level& lv, Vec2 uv) {
    // Texel centres sit at half-integers: shift so they land on integers.
    const double x = uv.x * lv.width - 0.5, y = uv.y * lv.height - 0.5;
    const double fx = std::floor(x), fy = std::floor(y);
    return {static_cast<int>(fx), static_cast<int>(fy), static_cast<float>(x - fx), static_cast<float>(y - fy)};
}

// The cells of N points in one level each (bilinear_cell), structure of
// arrays: cell(i) is point i's.
template <int N>
struct BilinearCells {
    int32_t i0[N], j0[N];
    float tx[N], ty[N];
    BilinearCell cell(int i) const { return {i0[i], j0[i], tx[i], ty[i]}; }
};

// bilinear_cell for L points in lanes, in levels of width w and height h
// (per lane, in texels), into cells g..g + L: the same bits. Returns the
// lanes whose cells lie inside their level (BilinearCell::inside: on the
// floors it converts, 0 <= i0 < width - 1 and 0 <= j0 < height - 1).
template <int L, int N>
FFMIP_LANES_INLINE simd::Mask<L> bilinear_cells(const simd::Vec<double, L>& w, const simd::Vec<double, L>& h,
                                                const Vec2Lanes<L>& uv, BilinearCells<N>& cells, int g) {
    const simd::Vec<double, L> x = uv.x * w - 0.5, y = uv.y * h - 0.5;
    const simd::Vec<double, L> fx = simd::floor<L>(x), fy = simd::floor<L>(y);
    simd::store<L>(cells.i0 + g, __builtin_convertvector(fx, simd::Vec<int32_t, L>));
    simd::store<L>(cells.j0 + g, __builtin_convertvector(fy, simd::Vec<int32_t, L>));
    simd::store<L>(cells.tx + g, __builtin_convertvector(x - fx, simd::Vec<float, L>));
    simd::store<L>(cells.ty + g, __builtin_convertvector(y - fy, simd::Vec<float, L>));
    return (fx >= 0) & (fx < w - 1) & (fy >= 0) & (fy < h - 1);
}

// bilinear_value's interpolation where the cell lies inside its level
// (cell.inside(lv)). Where registers hold 8 floats, both rows' texel pairs,
// 32 bytes each, in one vector of two texels, so that the two lerps along x
// are one ([bottom | top]) before the lerp along y; with 4-float registers the
// lerps one texel at a time (the wider vectors' shuffles split into single
// elements there). The same bits either way: each lane's lerps are the same.
FFMIP_LANES_INLINE Color4 bilinear_inside(const Level& lv, const BilinearCell& cell) {
    const Color4* row0 = &lv.at(cell.i0, cell.j0);
    const Color4* row1 = row0 + lv.width;
    if constexpr (simd::kDoubleLanes < 4) {
        return lerp(lerp(row0[0], row0[1], cell.tx), lerp(row1[0], row1[1], cell.tx), cell.ty);
    } else {
        using F8 = simd::Vec<float, 8>;
        const F8 r0 = simd::load<8>(reinterpret_cast<const float*>(row0));
        const F8 r1 = simd::load<8>(reinterpret_cast<const float*>(row1));
        const F8 left = __builtin_shufflevector(r0, r1, 0, 1, 2, 3, 8, 9, 10, 11);
        const F8 right = __builtin_shufflevector(r0, r1, 4, 5, 6, 7, 12, 13, 14, 15);
        const F8 rows = left + (right - left) * cell.tx;  // lerp(row0[0], row0[1], tx) | the same in row1
        const Lanes4 bottom = __builtin_shufflevector(rows, rows, 0, 1, 2, 3);
        const Lanes4 top = __builtin_shufflevector(rows, rows, 4, 5, 6, 7);
        return {bottom + (top - bottom) * cell.ty};
    }
}

// bilinear_value's interpolation where the cell crosses the level's edge:
// each axis wrapped once, two columns and two rows serving all four texels.
// Out of line, so that the loops taking many cells keep only the inside path.
// The cell by value: its fields are worked out on that path only.
__attribute__((noinline)) inline Color4 bilinear_wrapped(const MipMap& mip, const Level& lv, BilinearCell cell) {
    int i1 = cell.i0 + 1, j1 = cell.j0 + 1, iw = cell.i0, jw = cell.j0;
    const bool in_i0 = wrap_index(iw, lv.width, mip.wrap_u()), in_i1 = wrap_index(i1, lv.width, mip.wrap_u());
    const bool in_j0 = wrap_index(jw, lv.height, mip.wrap_v()), in_j1 = wrap_index(j1, lv.height, mip.wrap_v());
    auto at = [&](bool in_i, int i, bool in_j, int j) { return in_i && in_j ? lv.at(i, j) : Color4{}; };
    const Color4 bottom = lerp(at(in_i0, iw, in_j0, jw), at(in_i1, i1, in_j0, jw), cell.tx);
    const Color4 top = lerp(at(in_i0, iw, in_j1, j1), at(in_i1, i1, in_j1, j1), cell.tx);
    return lerp(bottom, top, cell.ty);
}

// Bilinear interpolation of level lv over its cell, without a texel count
// (for callers that count a pixel's texels at once).
FFMIP_LANES_INLINE Color4 bilinear_value(const MipMap& mip, const Level& lv, const BilinearCell& cell) {
    return cell.inside(lv) ? bilinear_inside(lv, cell) : bilinear_wrapped(mip, lv, cell);
}

// Bilinear interpolation of level lv over its cell; adds its fetches to texels.
FFMIP_LANES_INLINE Color4 bilinear_in(const MipMap& mip, const Level& lv, const BilinearCell& cell, int32_t& texels) {
    texels += 4;
    return bilinear_value(mip, lv, cell);
}

// Bilinear interpolation of level l at a UV point; adds its fetches to texels.
inline Color4 bilinear_at(const MipMap& mip, int l, Vec2 uv, int32_t& texels) {
    const Level& lv = mip.level(l);
    return bilinear_in(mip, lv, bilinear_cell(lv, uv), texels);
}

// Trilinear's level (eqs 4-5): log2 of the longer derivative in level-0
// texels, clamped to the pyramid; 0 for magnified and zero-size footprints.
inline double trilinear_lambda(const MipMap& mip, const Footprint& fp) {
    const Vec2 s = texel_scale(mip, 0);
    const Vec2 r1 = fp.r1(), r2 = fp.r2();
    const Vec2 a{r1.x * s.x, r1.y * s.y}, b{r2.x * s.x, r2.y * s.y};
    const double q2 = std::max(dot(a, a), dot(b, b));  // q^2: log2 q = log2(q^2) / 2, no square root
    if (!(q2 > 1)) return 0.0;
    return std::min(0.5 * log2_fast(q2), static_cast<double>(mip.levels() - 1));
}

// Trilinear's blend: bilinear(l, 0) in l = floor(lambda) and bilinear(l + 1, 1)
// in the next level, lerp by the fraction; the next level read only where
// lambda has a fraction and that level exists.
template <class Bilinear>
inline Color4 trilinear_blend(const MipMap& mip, double lambda, Bilinear&& bilinear) {
    const int l = static_cast<int>(lambda);  // lambda >= 0: truncation is floor
    const float f = static_cast<float>(lambda - l);
    const Color4 fine = bilinear(l, 0);
    if (f == 0.f || l + 1 >= mip.levels()) return fine;
    return lerp(fine, bilinear(l + 1, 1), f);
}

// Trilinear: bilinear in floor(lambda) and the next level, lerp by the fraction.
inline Color4 trilinear_at(const MipMap& mip, double lambda, Vec2 uv, int32_t& texels) {
    return trilinear_blend(mip, lambda, [&](int l, int) { return bilinear_at(mip, l, uv, texels); });
}

inline Sample sample_bilinear(const MipMap& mip, const Footprint& fp) {
    Sample r;
    r.color = bilinear_at(mip, 0, fp.center(), r.texels);
    r.path = FilterPath::Bilinear;
    return r;
}

// Trilinear at level lambda (trilinear_lambda) and UV point uv.
inline Sample trilinear_sample(const MipMap& mip, double lambda, Vec2 uv) {
    Sample r;
    r.color = trilinear_at(mip, lambda, uv, r.texels);
    r.level = static_cast<float>(lambda);
    r.path = FilterPath::Trilinear;
    return r;
}

inline Sample sample_trilinear(const MipMap& mip, const Footprint& fp) {
    return trilinear_sample(mip, trilinear_lambda(mip, fp), fp.center());
}

// ---- Trilinear in two steps, for a batch that asks for texels ahead ----------

// Whether level lv is large enough for its texels to leave the caches during a
// batch: 64 x 64 texels (64 KiB of RGBA floats) and up. Asking for a smaller
// level's only costs instructions.
inline bool worth_prefetching(const Level& lv) { return int64_t{lv.width} * lv.height >= 64 * 64; }

// Asks the memory system for the four texels of a cell of level lv, where they
// lie inside the level (the wrapped ones at an edge are left to the lookup)
// and it is worth it; prefetch_bilinear: those bilinear_at reads at uv in
// level l.
inline void prefetch_cell(const Level& lv, const BilinearCell& cell) {
    if (worth_prefetching(lv) && cell.inside(lv)) {
        const Color4* row0 = &lv.at(cell.i0, cell.j0);
        // A pair of texels (32 bytes) straddles two cache lines one time in four.
        prefetch(row0), prefetch(row0 + 1), prefetch(row0 + lv.width), prefetch(row0 + lv.width + 1);
    }
}
inline void prefetch_bilinear(const MipMap& mip, int l, Vec2 uv) {
    const Level& lv = mip.level(l);
    prefetch_cell(lv, bilinear_cell(lv, uv));
}

// prepare_trilinear() plans a pixel (its TrilinearPending, sample.h),
// prefetch_trilinear() asks for the texels it reads, finish_trilinear()
// filters it, with the result of sample_trilinear().
inline void prepare_trilinear(const MipMap& mip, TrilinearPending& p) {
    p.lambda = trilinear_lambda(mip, p.fp);
    p.uv = p.fp.center();
}
// The second level only where lambda has a fraction: trilinear_blend reads it
// only there (magnified footprints, lambda 0, read level 0 alone).
inline void prefetch_trilinear(const MipMap& mip, const TrilinearPending& p) {
    const int l = static_cast<int>(p.lambda);
    prefetch_bilinear(mip, l, p.uv);
    if (p.lambda > l && l + 1 < mip.levels()) prefetch_bilinear(mip, l + 1, p.uv);
}

inline Sample finish_trilinear(const MipMap& mip, const TrilinearPending& p) {
    return trilinear_sample(mip, p.lambda, p.uv);
}

// ---- Nearest, bilinear and trilinear on blocks of pixels ---------------------
//
// A mode's plans for a block of N pixels (N a multiple of the copy's
// simd::kDoubleLanes) hold their texel addresses, structure of arrays:
// plan(fp) works them out in lanes from footprints fp[0..N) as make_footprints
// leaves them (any finite ones in lanes whose pixels are invalid or past the
// batch's end), prefetch(i) asks for pixel i's texels, and finish(i) filters
// it: for bilinear and trilinear the same bits as sample_bilinear and
// sample_trilinear per pixel.

// fp[0..N) in lanes (footprints hold their corners as the quads do).
template <int N>
FFMIP_LANES_INLINE QuadLanes<N> footprint_lanes(const Footprint* fp) {
    return load_quads<N>(&fp[0].uv.p[0].x, N);
}

// Width and height, in texels, of level l[i] in lane i.
template <int N>
FFMIP_LANES_INLINE void level_sizes(const MipMap& mip, const simd::Vec<int32_t, N>& l, simd::Vec<double, N>& w,
                                    simd::Vec<double, N>& h) {
    for (int i = 0; i < N; ++i) {
        const Level& lv = mip.level(l[i]);
        w[i] = lv.width, h[i] = lv.height;
    }
}

// Nearest: the level-0 texel the pixel's centre lies in (floor puts a centre
// on a texel boundary in the texel to its right and top).
template <int N>
struct NearestPlans {
    int32_t i[N], j[N];

    FFMIP_LANES_INLINE void plan(const MipMap& mip, const Footprint* fp) {
        constexpr int L = simd::kDoubleLanes;
        const Vec2 s = texel_scale(mip, 0);
        for (int g = 0; g < N; g += L) {
            const Vec2Lanes<L> c = centers<L>(footprint_lanes<L>(fp + g));
            simd::store<L>(i + g, __builtin_convertvector(simd::floor<L>(c.x * s.x), simd::Vec<int32_t, L>));
            simd::store<L>(j + g, __builtin_convertvector(simd::floor<L>(c.y * s.y), simd::Vec<int32_t, L>));
        }
    }
    void prefetch(const MipMap&, int) const {}
    Sample finish(const MipMap& mip, int k) const {
        Sample r;
        r.color = mip.texel(0, i[k], j[k]);
        r.texels = 1;
        r.path = FilterPath::Nearest;
        return r;
    }
};

template <int N>
struct BilinearPlans {
    BilinearCells<N> cells;  // in level 0

    FFMIP_LANES_INLINE void plan(const MipMap& mip, const Footprint* fp) {
        constexpr int L = simd::kDoubleLanes;
        const Vec2 s = texel_scale(mip, 0);
        for (int g = 0; g < N; g += L)
            bilinear_cells<L>(simd::splat<L>(s.x), simd::splat<L>(s.y), centers<L>(footprint_lanes<L>(fp + g)), cells, g);
    }
    void prefetch(const MipMap& mip, int k) const { prefetch_cell(mip.level(0), cells.cell(k)); }
    Sample finish(const MipMap& mip, int k) const {
        Sample r;
        r.color = bilinear_in(mip, mip.level(0), cells.cell(k), r.texels);
        r.path = FilterPath::Bilinear;
        return r;
    }
};

// trilinear_lambda of N footprints in lanes.
template <int N>
FFMIP_LANES_INLINE simd::Vec<double, N> trilinear_lambdas(const MipMap& mip, const QuadLanes<N>& q) {
    using D = simd::Vec<double, N>;
    const Vec2 s = texel_scale(mip, 0);
    const D r1x = ((q.x[1] - q.x[0]) + (q.x[2] - q.x[3])) * 0.5, r1y = ((q.y[1] - q.y[0]) + (q.y[2] - q.y[3])) * 0.5;
    const D r2x = ((q.x[3] - q.x[0]) + (q.x[2] - q.x[1])) * 0.5, r2y = ((q.y[3] - q.y[0]) + (q.y[2] - q.y[1])) * 0.5;
    const D ax = r1x * s.x, ay = r1y * s.y, bx = r2x * s.x, by = r2y * s.y;
    const D q2 = simd::max<N>(ax * ax + ay * ay, bx * bx + by * by);
    const D lambda = simd::min<N>(0.5 * log2_fast<N>(q2), simd::splat<N>(static_cast<double>(mip.levels() - 1)));
    return q2 > 1 ? lambda : simd::splat<N>(0.0);
}

// Trilinear: each pixel's level and its cells in the two levels it blends.
template <int N>
struct TrilinearPlans {
    double lambda[N];
    // At floor(lambda) and the next level (clamped to the pyramid: read only
    // where lambda has a fraction and that level exists).
    BilinearCells<N> cells[2];

    FFMIP_LANES_INLINE void plan(const MipMap& mip, const Footprint* fp) {
        constexpr int L = simd::kDoubleLanes;
        const simd::Vec<int32_t, L> top = simd::splat<L>(mip.levels() - 1);
        for (int g = 0; g < N; g += L) {
            const QuadLanes<L> q = footprint_lanes<L>(fp + g);
            const simd::Vec<double, L> lambdas = trilinear_lambdas<L>(mip, q);
            simd::store<L>(lambda + g, lambdas);
            const Vec2Lanes<L> uv = centers<L>(q);
            // lambda >= 0: truncation is floor.
            const simd::Vec<int32_t, L> l = __builtin_convertvector(lambdas, simd::Vec<int32_t, L>);
            simd::Vec<double, L> w, h;
            level_sizes<L>(mip, l, w, h);
            bilinear_cells<L>(w, h, uv, cells[0], g);
            level_sizes<L>(mip, l < top ? l + 1 : top, w, h);
            bilinear_cells<L>(w, h, uv, cells[1], g);
        }
    }
    void prefetch(const MipMap& mip, int k) const {
        // Level l + 1 is smaller than l: not worth it where l is not.
        const int l = static_cast<int>(lambda[k]);
        const Level& fine = mip.level(l);
        if (!worth_prefetching(fine)) return;
        prefetch_cell(fine, cells[0].cell(k));
        if (lambda[k] > l && l + 1 < mip.levels()) prefetch_cell(mip.level(l + 1), cells[1].cell(k));
    }
    Sample finish(const MipMap& mip, int k) const {
        Sample r;
        r.color = trilinear_blend(mip, lambda[k], [&](int l, int which) {
            return bilinear_in(mip, mip.level(l), cells[which].cell(k), r.texels);
        });
        r.level = static_cast<float>(lambda[k]);
        r.path = FilterPath::Trilinear;
        return r;
    }
};

}  // namespace ffmip::FFMIP_ISA_NS
