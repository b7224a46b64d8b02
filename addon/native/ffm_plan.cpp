// FFM's plan for one footprint (ffm.h): the table shape, the level at which
// its window holds the snapped corners, and the corners in window grid
// coordinates.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>

#if defined(__SSE4_1__)
#include <immintrin.h>  // the AVX copies' intrinsics too: GCC declares them all
#endif

#include "ffm_internal.h"
#include "footprint.h"
#include "log2.h"
#include "simd.h"

#include "isa_begin.h"

#include "simd_isa.h"

namespace ffmip::FFMIP_ISA_NS {

namespace {

// ---- Snapping the corners at one level ------------------------------------------------

// Corners snapped at one level: grid coordinates and their extent.
struct Snapped {
    int gx[4], gy[4];
    int x0, y0;  // lower-left of the extent: the window's anchor
    int w, h;    // positions spanned minus one
};

// Snaps the corners of q0 (level-0 texels) at a level whose texels span
// 1/scale level-0 texels; both rules are floor(x + offset) in the level's
// texel coordinates:
//  * Midpoint (offset 0): the mid-point of the texel the corner lies in.
//  * Integer (offset 1/2): the nearest texel-grid corner.
// floor() decides ties the same way for both: a corner on a grid line (MS) or
// half-way between two (I) goes to the right and top (the paper's tie rule),
// at negative coordinates and across repeat seams alike. Each corner snaps on
// its own, so the result cannot depend on the corners' order.
Snapped snap(const Quad& q0, const Vec2& scale, Snapping snapping) {
    Snapped s;
    const double offset = snapping == Snapping::Midpoint ? 0.0 : 0.5;
#if defined(__SSE4_1__)
    // Two corners' coordinates to an instruction (four with AVX), and the
    // extent from minima and maxima of (u, v) pairs. The same operations as
    // the scalar code below, so the same cells.
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
    const __m256d sc = _mm256_set_pd(scale.y, scale.x, scale.y, scale.x), off = _mm256_set1_pd(offset);
    auto cells = [&](int k) {  // corners k and k + 1: x y x y
        return _mm256_cvttpd_epi32(_mm256_floor_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(&q0.p[k].x), sc), off)));
    };
    const __m128i c01 = cells(0);  // x0 y0 x1 y1
    const __m128i c23 = cells(2);  // x2 y2 x3 y3
#else
    const __m128d sc = _mm_set_pd(scale.y, scale.x), off = _mm_set1_pd(offset);
    auto cell = [&](int k) {
        return _mm_cvttpd_epi32(_mm_floor_pd(_mm_add_pd(_mm_mul_pd(_mm_loadu_pd(&q0.p[k].x), sc), off)));
    };
    const __m128i c01 = _mm_unpacklo_epi64(cell(0), cell(1));  // x0 y0 x1 y1
    const __m128i c23 = _mm_unpacklo_epi64(cell(2), cell(3));  // x2 y2 x3 y3
#endif
    const __m128i a = _mm_shuffle_epi32(c01, _MM_SHUFFLE(3, 1, 2, 0));  // x0 x1 y0 y1
    const __m128i b = _mm_shuffle_epi32(c23, _MM_SHUFFLE(3, 1, 2, 0));  // x2 x3 y2 y3
    _mm_storeu_si128(reinterpret_cast<__m128i*>(s.gx), _mm_unpacklo_epi64(a, b));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(s.gy), _mm_unpackhi_epi64(a, b));
    __m128i lo = _mm_min_epi32(c01, c23), hi = _mm_max_epi32(c01, c23);
    lo = _mm_min_epi32(lo, _mm_shuffle_epi32(lo, _MM_SHUFFLE(1, 0, 3, 2)));  // lanes 0, 1: min x, min y
    hi = _mm_max_epi32(hi, _mm_shuffle_epi32(hi, _MM_SHUFFLE(1, 0, 3, 2)));
    const __m128i extent = _mm_sub_epi32(hi, lo);
    s.x0 = _mm_cvtsi128_si32(lo), s.y0 = _mm_extract_epi32(lo, 1);
    s.w = _mm_cvtsi128_si32(extent), s.h = _mm_extract_epi32(extent, 1);
#else
    const Quad q = q0.scaled(scale.x, scale.y);
    for (int k = 0; k < 4; ++k) {
        s.gx[k] = static_cast<int>(std::floor(q.p[k].x + offset));
        s.gy[k] = static_cast<int>(std::floor(q.p[k].y + offset));
    }
    s.x0 = std::min({s.gx[0], s.gx[1], s.gx[2], s.gx[3]});
    s.y0 = std::min({s.gy[0], s.gy[1], s.gy[2], s.gy[3]});
    s.w = std::max({s.gx[0], s.gx[1], s.gx[2], s.gx[3]}) - s.x0;
    s.h = std::max({s.gy[0], s.gy[1], s.gy[2], s.gy[3]}) - s.y0;
#endif
    return s;
}

// Whether a window of gw x gh snap positions anchored at the extent's
// lower-left holds every snapped corner.
bool fits(const Snapped& s, int gw, int gh) { return s.w < gw && s.h < gh; }

// The plan's window and corners from s, for a window of gw x gh snap positions.
void place(const Snapped& s, int gw, int gh, FFMFilter::Plan& p) {
    p.x0 = s.x0, p.y0 = s.y0;
    // Into locals first: stores through p could alias s, which kept the
    // compiler from treating the four corners at once.
    int gx[4], gy[4], pos[4];
    for (int k = 0; k < 4; ++k) {
        gx[k] = s.gx[k] - s.x0, gy[k] = s.gy[k] - s.y0;
        pos[k] = gx[k] + gy[k] * gw;
    }
    std::memcpy(p.gx, gx, sizeof gx), std::memcpy(p.gy, gy, sizeof gy), std::memcpy(p.pos, pos, sizeof pos);
    p.extent[0] = s.w, p.extent[1] = s.h;
    // Every corner on the window's grid: its position indexes the table.
    for (int k = 0; k < 4; ++k) FFMIP_DCHECK(gx[k] >= 0 && gx[k] < gw && gy[k] >= 0 && gy[k] < gh);
}

}  // namespace

// ---- The filter's per-batch state ------------------------------------------------------

FFMFilter::FFMFilter(const MipMap& mip, const FilterOptions& opt)
    : mip_(mip), opt_(opt) {
    FFMIP_DCHECK(valid_M(opt.M));
    for (const auto& [a, b] : window_shapes(opt.M))
        shapes_.push_back({a, b, snap_positions(a, opt.snapping), snap_positions(b, opt.snapping), 1.0 / a, 1.0 / b,
                           double(a) / b, double(b) / a});
    FFMIP_DCHECK(shapes_.size() <= std::size(tables_));
    const Vec2 s0 = texel_scale(mip, 0);
    for (int l = 0; l < mip.levels(); ++l) {
        const Vec2 sl = texel_scale(mip, l);
        level_scale_.push_back({sl.x / s0.x, sl.y / s0.y});
    }
}

// ---- Level and window (eqs 8-11, fit step) ---------------------------------------
//
// Eq 9's rounding, decided: of the two table shapes around eq 8's
// a = sqrt(M f), the one whose window reaches the finer level; on equal
// levels the one whose aspect is nearer the bounding box's. (The level
// max(u/a, v/b) is unimodal in log a, so no other shape does better before the
// fit step.) With fit, the level then rises until the window holds every
// snapped corner (a snapped footprint can straddle one texel more than
// u / 2^level), or, with I, may start one level finer; without it, eq 11's
// level stands.
//
// The fit step's search starts at eq 11's level, where the unsnapped box fits
// the window, except that rounding to the nearest grid corner (I) can shrink an
// extent by up to a texel, so an I window one level finer may hold the snapped
// corners. Never two: the extent doubles a level down and is over a/2 at eq 11's.
// The candidates and the search's first level are worked out in lanes
// (plan_lanes), the rare further levels per footprint (FFMFilter::search).

namespace {

// What plan_lanes leaves for N footprints besides their plans, footprint k's
// in element k: the candidates and the first level the search tries, for the
// footprints whose plan the search still has to find (written only for the
// lane groups that hold one, where plan_lanes returns false: elements of the
// others are left unset).
template <int N>
struct PlanLanes {
    int64_t i0[N], i1[N], level0[N], level1[N], second_nearer[N];
    int64_t start[N];   // the search's first level
    int64_t placed[N];  // whether plan_lanes wrote the whole plan (all bits set) or left it to the search (0)

    FFMFilter::Candidates candidates(int k) const {
        return {static_cast<int>(i0[k]), static_cast<int>(i1[k]), static_cast<int>(level0[k]),
                static_cast<int>(level1[k]), second_nearer[k] != 0};
    }
};

// Writes the first `fields` ints of plans out[0..L) (FFMFilter::Plan's order;
// a multiple of 4, or of L where L is 2) from field[f], which holds field f of
// the L plans in its lanes: transposed in tiles of up to 4 plans by 4 fields,
// each tile row one plan's four fields, stored at once.
template <int L>
FFMIP_LANES_INLINE void store_plans(const simd::Vec<int32_t, L>* field, int fields, FFMFilter::Plan* out) {
    constexpr int C = L < 4 ? L : 4;
    static_assert(sizeof(FFMFilter::Plan) == 20 * sizeof(int) && 20 % C == 0, "a plan is whole tiles of ints");
    for (int h = 0; h < L; h += C)
        for (int f = 0; f < fields; f += C) {
            simd::Vec<int32_t, C> rows[C];
            for (int c = 0; c < C; ++c) std::memcpy(&rows[c], reinterpret_cast<const int32_t*>(&field[f + c]) + h, sizeof rows[c]);
            simd::transpose<C, int32_t>(rows);
            for (int i = 0; i < C; ++i) std::memcpy(reinterpret_cast<int*>(&out[h + i]) + f, &rows[i], sizeof rows[i]);
        }
}

// The plan's steps in lanes for the L footprints q (level-0 texels): their
// plans into out[0..L), and what the search needs into element g on of r; M
// the window's texels, shapes (a, M / a) for a = 2^(i+1), i = 0 .. last,
// levels 0 .. top scaled by level_scale. Every shape's a, b and their ratios
// are powers of two, made from their exponents; the arithmetic is search()'s,
// snap()'s, choose()'s and place()'s, lane by lane. Without fit, eq 11's
// level and shape are the plan (its first four fields); with it, where
// neither candidate holds the corners snapped at the search's first level,
// the search finds the plan (r.placed). Returns whether every plan is whole
// (r then left as it was).
template <int L, int N>
FFMIP_LANES_INLINE bool plan_lanes(const QuadLanes<L>& q, int M, int last, int top, const Vec2* level_scale,
                                   Snapping snapping, bool fit, PlanLanes<N>& r, int g, FFMFilter::Plan* out) {
    using D = simd::Vec<double, L>;
    using I = simd::Vec<int64_t, L>;
    using U = simd::Vec<uint64_t, L>;
    using I32 = simd::Vec<int32_t, L>;
    auto lo = [](const D* v) { return simd::min<L>(simd::min<L>(v[0], v[1]), simd::min<L>(v[2], v[3])); };
    auto hi = [](const D* v) { return simd::max<L>(simd::max<L>(v[0], v[1]), simd::max<L>(v[2], v[3])); };
    auto imin = [](const auto& a, const auto& b) { return b < a ? b : a; };  // std::min
    auto imax = [](const auto& a, const auto& b) { return a < b ? b : a; };  // std::max
    auto narrow = [](const I& v) { return __builtin_convertvector(v, I32); };
    // Guard: a footprint with no extent on an axis has the extent of a tiny
    // one (which also keeps the ratios below normal numbers for the exponents).
    const D tiny = simd::splat<L>(1e-9);
    const D du = simd::max<L>(hi(q.x) - lo(q.x), tiny), dv = simd::max<L>(hi(q.y) - lo(q.y), tiny);
    // Biased exponents (floor(log2 x) + 1023) of finite, normal x > 0.
    auto biased_exponent = [](const D& x) { return (I)(((U)x >> 52) & 0x7ff); };
    auto pow2 = [](const I& k) { return (D)((k + 1023) << 52); };  // 2^k, |k| < 1023
    const I top_i = simd::splat<L>(int64_t{top}), last_i = simd::splat<L>(int64_t{last});
    const I zero = simd::splat<L>(int64_t{0}), one = simd::splat<L>(int64_t{1});
    const I M_i = simd::splat<L>(int64_t{M});
    // floor(log2(a*) - 1) = floor(floor(log2(M du / dv)) / 2) - 1, with
    // floor(e / 2) = floor((e + 1024) / 2) - 512 from the biased exponent e + 1023 >= 1.
    const I e = biased_exponent(static_cast<double>(M) * du / dv);
    const I i0 = imin(imax(((e + 1) >> 1) - 513, zero), last_i);
    // Where a* is off the end of the shapes, the last one twice.
    const I i1 = imin(i0 + 1, last_i);
    const I log2_M = simd::splat<L>(int64_t{floor_log2(M)});
    const D rho = dv / du, inv_rho = 1 / rho;
    // Eq 11's level of shape i, and its aspect error.
    auto level_of = [&](const I& i) {
        const I log2_a = i + 1, log2_b = log2_M - log2_a;
        const D need = simd::max<L>(du * pow2(-log2_a), dv * pow2(-log2_b));
        // ceil(log2 need): the exponent, one more where the mantissa has bits.
        const U bits = (U)need;
        const I ceil_log2 = biased_exponent(need) - 1023 - (I)((bits & ((uint64_t(1) << 52) - 1)) != 0);
        return need > 1.0 ? imin(ceil_log2, top_i) : zero;
    };
    auto aspect = [&](const I& i) {
        const I log2_a = i + 1, log2_b = log2_M - log2_a;
        return simd::max<L>(pow2(log2_a - log2_b) * rho, pow2(log2_b - log2_a) * inv_rho);
    };
    const I level0 = level_of(i0), level1 = level_of(i1);
    const I second_nearer = (I)(aspect(i1) < aspect(i0));
    // The plan's first four fields (choose()) for shape index i at level l:
    // a and b from the one index narrowed (32-bit shifts, as the fields are).
    I32 field[20];
    auto choose = [&](const I& i, const I& l) {
        const I32 shift = narrow(i) + 1;
        field[0] = narrow(l), field[1] = shift - 1;
        field[2] = simd::splat<L>(int32_t{1}) << shift, field[3] = simd::splat<L>(int32_t{M}) >> shift;
    };
    if (!fit) {
        // finish_plan's choice without the fit step: eq 11's finer level, on
        // equal levels the nearer aspect.
        const I second = (level1 < level0) | ((level1 == level0) & second_nearer);
        choose(second ? i1 : i0, second ? level1 : level0);
        store_plans<L>(field, 4, out);
        return true;
    }

    // The search's first level, and the corners snapped there (snap()).
    const int64_t slack = snapping == Snapping::Integer ? 1 : 0;
    const I start = imax(imin(level0, level1) - slack, zero);
    static_assert(sizeof(Vec2) == 2 * sizeof(double), "level_scale's x and y interleave");
    const D sx = gather<L>(&level_scale[0].x, start * 2), sy = gather<L>(&level_scale[0].y, start * 2);
    const double offset = snapping == Snapping::Midpoint ? 0.0 : 0.5;
    I32 gx[4], gy[4];
    for (int c = 0; c < 4; ++c) {
        gx[c] = __builtin_convertvector(simd::floor<L>(q.x[c] * sx + offset), I32);
        gy[c] = __builtin_convertvector(simd::floor<L>(q.y[c] * sy + offset), I32);
    }
    const I32 x0 = imin(imin(gx[0], gx[1]), imin(gx[2], gx[3])), y0 = imin(imin(gy[0], gy[1]), imin(gy[2], gy[3]));
    const I32 w = imax(imax(gx[0], gx[1]), imax(gx[2], gx[3])) - x0;
    const I32 h = imax(imax(gy[0], gy[1]), imax(gy[2], gy[3])) - y0;
    // fits() for each candidate's grid (snap_positions: a or a + 1 positions).
    const I w64 = __builtin_convertvector(w, I), h64 = __builtin_convertvector(h, I);
    auto holds = [&](const I& i, const I& level) {
        const I a = one << (i + 1), b = M_i >> (i + 1);
        return (level <= start + slack) & (w64 < a + slack) & (h64 < b + slack);
    };
    const I ok0 = (I)holds(i0, level0), ok1 = (I)holds(i1, level1);
    // What the search needs, only where it has a footprint to search for.
    const bool whole = !simd::any<L>(~(ok0 | ok1));
    if (!whole) {
        simd::store<L>(r.placed + g, ok0 | ok1);
        simd::store<L>(r.i0 + g, i0), simd::store<L>(r.i1 + g, i1);
        simd::store<L>(r.level0 + g, level0), simd::store<L>(r.level1 + g, level1);
        simd::store<L>(r.second_nearer + g, second_nearer), simd::store<L>(r.start + g, start);
    }
    // Where either holds them, the plan at the first level (finish_plan's
    // choice, then place()); elsewhere the search overwrites what is stored.
    const I second = ok1 & (~ok0 | second_nearer);
    const I shape = second ? i1 : i0;
    choose(shape, start);
    const I32 grid_w = field[2] + static_cast<int32_t>(slack);
    field[4] = x0, field[5] = y0, field[6] = w, field[7] = h;
    for (int c = 0; c < 4; ++c) {
        field[8 + c] = gx[c] - x0, field[12 + c] = gy[c] - y0;
        field[16 + c] = field[8 + c] + field[12 + c] * grid_w;
    }
    store_plans<L>(field, 20, out);
    return whole;
}

}  // namespace

inline void FFMFilter::choose(int shape, int l, Plan& best) const {
    FFMIP_DCHECK(shape >= 0 && shape < static_cast<int>(shapes_.size()) && l >= 0 && l < mip_.levels());
    best.shape = shape;
    best.a = shapes_[shape].a, best.b = shapes_[shape].b;
    best.level = l;
}

template <class Lanes>
FFMIP_LANES_INLINE bool FFMFilter::finish_plan(const Quad& q0, const Lanes& r, int k, Plan& best) const {
    if (r.placed[k]) return true;
    return search(q0, r.candidates(k), static_cast<int>(r.start[k]) + 1, best);
}

bool FFMFilter::plan(const Quad& q0, bool fit, Plan& best) const {
    bool planned;
    plan_quads(&q0, 1, fit, &best, &planned);
    return planned;
}

void FFMFilter::plan_quads(const Quad* q0, int n, bool fit, Plan* p, bool* planned) const {
    constexpr int L = simd::kDoubleLanes;
    FFMIP_DCHECK(n >= 1 && n <= L);
    PlanLanes<L> r;
    Plan lanes[L];
    const bool whole = plan_lanes<L>(load_quads<L>(&q0[0].p[0].x, n), opt_.M, static_cast<int>(shapes_.size()) - 1,
                                     mip_.levels() - 1, level_scale_.data(), opt_.snapping, fit, r, 0, lanes);
    for (int k = 0; k < n; ++k) {
        p[k] = lanes[k];
        planned[k] = whole || finish_plan(q0[k], r, k, p[k]);
    }
}

void FFMFilter::plan_block(const Footprint* fp, int n, bool fit, Quad* q0, Plan* window, bool* planned) const {
    constexpr int L = simd::kDoubleLanes, kMaxBlock = 16;
    FFMIP_DCHECK(n % L == 0 && n <= kMaxBlock);
    PlanLanes<kMaxBlock> r;
    const Vec2 s = texel_scale(mip_, 0);
    for (int g = 0; g < n; g += L) {
        QuadLanes<L> q;
        if (fp) {
            q = load_quads<L>(&fp[g].uv.p[0].x, L);
            // to_level0's products.
            for (int k = 0; k < 4; ++k) q.x[k] = q.x[k] * s.x, q.y[k] = q.y[k] * s.y;
            store_quads<L>(q, &q0[g].p[0].x, L);
        } else {
            q = load_quads<L>(&q0[g].p[0].x, L);
        }
        const bool whole = plan_lanes<L>(q, opt_.M, static_cast<int>(shapes_.size()) - 1, mip_.levels() - 1,
                                         level_scale_.data(), opt_.snapping, fit, r, g, window + g);
        for (int k = g; k < g + L; ++k) planned[k] = whole || finish_plan(q0[k], r, k, window[k]);
    }
}

bool FFMFilter::search(const Quad& q0, const Candidates& c, int from, Plan& best) const {
    // Locals, not members: the stores to best below could alias the vectors'
    // storage for all the compiler knows, which made it reload them per level.
    const Shape* shapes = shapes_.data();
    const Vec2* level_scale = level_scale_.data();
    const int top = mip_.levels() - 1;
    const int last = static_cast<int>(shapes_.size()) - 1;
    const Shape &s0 = shapes[c.i0], &s1 = shapes[c.i1];
    // The corners are snapped once per level, whatever the shape.
    const int slack = opt_.snapping == Snapping::Integer ? 1 : 0;
    for (int l = from; l <= top; ++l) {
        const Snapped s = snap(q0, level_scale[l], opt_.snapping);
        const bool ok0 = c.level0 <= l + slack && fits(s, s0.grid_w, s0.grid_h),
                   ok1 = c.level1 <= l + slack && fits(s, s1.grid_w, s1.grid_h);
        if (ok0 || ok1) {
            const bool second = ok1 && (!ok0 || c.second_nearer);
            choose(second ? c.i1 : c.i0, l, best);
            const Shape& sh = second ? s1 : s0;
            place(s, sh.grid_w, sh.grid_h, best);
            return true;
        }
    }
    // Neither fits even at the top level (a footprint of many texture periods,
    // or a needle whose snapped extent outgrows the bracketing shapes): any
    // other shape that holds it there, before giving up.
    const Snapped s = snap(q0, level_scale[top], opt_.snapping);
    for (int k = 0; k <= last; ++k)
        if (fits(s, shapes[k].grid_w, shapes[k].grid_h)) {
            choose(k, top, best);
            place(s, shapes[k].grid_w, shapes[k].grid_h, best);
            return true;
        }
    best.shape = -1;
    return false;
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
