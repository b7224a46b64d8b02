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
#include "log2.h"

#include "isa_begin.h"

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

// Eq 9's rounding, decided: of the two table shapes around eq 8's
// a = sqrt(M f), the one whose window reaches the finer level; on equal
// levels the one whose aspect is nearer the bounding box's. (The level
// max(u/a, v/b) is unimodal in log a, so no other shape does better before the
// fit step.) With fit, the level then rises until the window holds every
// snapped corner (a snapped footprint can straddle one texel more than
// u / 2^level), or, with I, may start one level finer; without it, eq 11's
// level stands.
bool FFMFilter::plan(const Quad& q0, bool fit, Plan& best) const {
    const Box box = q0.bounds();
    // Guard: a footprint with no extent on an axis has the extent of a tiny
    // one (which also keeps the ratios below normal numbers for floor_log2).
    const double du = std::max(box.hi_x - box.lo_x, 1e-9), dv = std::max(box.hi_y - box.lo_y, 1e-9);
    // Locals, not members: the stores to best below could alias the vectors'
    // storage for all the compiler knows, which made it reload them per level.
    const Shape* shapes = shapes_.data();
    const Vec2* level_scale = level_scale_.data();
    const int top = mip_.levels() - 1;
    const int last = static_cast<int>(shapes_.size()) - 1;
    // shapes[i] has a = 2^(i+1); floor(log2(a*) - 1) from the exponent alone.
    const int e = floor_log2(opt_.M * du / dv);
    // The two candidates around a*: where a* is off the end of the shapes,
    // the last one twice, and every comparison below then keeps the first.
    const int i0 = std::clamp((e >= 0 ? e / 2 : (e - 1) / 2) - 1, 0, last), i1 = std::min(i0 + 1, last);
    const Shape &s0 = shapes[i0], &s1 = shapes[i1];

    // Eq 11's level of each candidate, and its aspect error. a and b are powers
    // of two, so du / a is du * (1 / a) bit for bit and (a dv) / (b du) is
    // (a / b) (dv / du): two divisions serve every candidate.
    const double rho = dv / du, inv_rho = 1 / rho;
    auto eq11_level = [&](const Shape& sh) {
        const double need = std::max(du * sh.inv_a, dv * sh.inv_b);
        return need > 1 ? std::min(ceil_log2(need), top) : 0;
    };
    auto aspect = [&](const Shape& sh) { return std::max(sh.a_over_b * rho, sh.b_over_a * inv_rho); };
    const int level0 = eq11_level(s0), level1 = eq11_level(s1);
    // Whether the second candidate wins a choice between the two.
    const bool second_nearer = aspect(s1) < aspect(s0);
    auto choose = [&](int shape, int l) {
        FFMIP_DCHECK(shape >= 0 && shape <= last && l >= 0 && l <= top);
        best.shape = shape;
        best.a = shapes[shape].a, best.b = shapes[shape].b;
        best.level = l;
    };
    if (!fit) {
        const bool second = level1 < level0 || (level1 == level0 && second_nearer);
        choose(second ? i1 : i0, second ? level1 : level0);
        return true;
    }
    // The finest level at which a candidate's window holds the snapped corners;
    // the corners are snapped once per level, whatever the shape. The search
    // starts at eq 11's level, where the unsnapped box fits the window, except
    // that rounding to the nearest grid corner (I) can shrink an extent by up
    // to a texel, so an I window one level finer may hold the snapped corners.
    // Never two: the extent doubles a level down and is over a/2 at eq 11's.
    const int slack = opt_.snapping == Snapping::Integer ? 1 : 0;
    for (int l = std::max(0, std::min(level0, level1) - slack); l <= top; ++l) {
        const Snapped s = snap(q0, level_scale[l], opt_.snapping);
        const bool ok0 = level0 <= l + slack && fits(s, s0.grid_w, s0.grid_h),
                   ok1 = level1 <= l + slack && fits(s, s1.grid_w, s1.grid_h);
        if (ok0 || ok1) {
            const bool second = ok1 && (!ok0 || second_nearer);
            choose(second ? i1 : i0, l);
            const Shape& sh = second ? s1 : s0;
            place(s, sh.grid_w, sh.grid_h, best);
            return true;
        }
    }
    // Neither fits even at the top level (a footprint of many texture periods,
    // or a needle whose snapped extent outgrows the bracketing shapes): any
    // other shape that holds it there, before giving up.
    const Snapped s = snap(q0, level_scale[top], opt_.snapping);
    for (int c = 0; c <= last; ++c)
        if (fits(s, shapes[c].grid_w, shapes[c].grid_h)) {
            choose(c, top);
            place(s, shapes[c].grid_w, shapes[c].grid_h, best);
            return true;
        }
    best.shape = -1;
    return false;
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
