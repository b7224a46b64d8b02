// Fast Footprint MIPmapping (Huettner & Strasser 1999) and the variants built
// on its level and window choice.
//
// Per pixel: pick the table shape a x b (a b = M) and the level at which an
// a x b window holds the snapped footprint (eqs 8-11 plus the fit step), snap
// the corners, split the snapped quad into two triangles, look their coverage
// vectors up and filter the window with their sum (eq 13), divided by the sum
// of the weights so that byte weights carry no bias.
#include <algorithm>
#include <climits>
#include <cstdint>
#include <cmath>
#include <cstring>
#include <optional>
#include <type_traits>

#if defined(__SSE4_1__)
#include <smmintrin.h>
#endif

#include "coverage.h"
#include "sampling.h"

namespace ffmip {

namespace {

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
    // A corner's two coordinates to an instruction, and the extent from
    // minima and maxima of (u, v) pairs: the scalar code took 70 instructions.
    // The same operations, so the same cells.
    const __m128d sc = _mm_set_pd(scale.y, scale.x), off = _mm_set1_pd(offset);
    auto cell = [&](int k) {
        return _mm_cvttpd_epi32(_mm_floor_pd(_mm_add_pd(_mm_mul_pd(_mm_loadu_pd(&q0.p[k].x), sc), off)));
    };
    const __m128i c01 = _mm_unpacklo_epi64(cell(0), cell(1));  // x0 y0 x1 y1
    const __m128i c23 = _mm_unpacklo_epi64(cell(2), cell(3));  // x2 y2 x3 y3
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

// Whether an a x b window anchored at the extent's lower-left holds every
// snapped corner: the extent spans no more than the window's snap positions.
bool fits(const Snapped& s, Snapping snapping, int a, int b) {
    return s.w < snap_positions(a, snapping) && s.h < snap_positions(b, snapping);
}

void place(const Snapped& s, Snapping snapping, FFMFilter::Plan& p) {
    const int gw = snap_positions(p.a, snapping);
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
}

// The two triangles of the snapped quad c[0..3] (grid coordinates), as corner
// indices. A simple non-convex quad splits on its interior diagonal; otherwise
// the shorter diagonal, and on equal lengths the one holding the smallest
// position, so the split depends on the corners, not on their labels. Returns
// whether either triangle has area: if not, snapping collapsed the quad onto
// a line or a point, and the tables hold nothing for it.
bool split(const FFMFilter::Plan& p, int tri[2][3]) {
    const int* pos = p.pos;
    auto x = [&](int k) { return p.gx[k]; };
    auto y = [&](int k) { return p.gy[k]; };
    auto area2 = [&](int i, int j, int k) {
        return (x(j) - x(i)) * (y(k) - y(i)) - (x(k) - x(i)) * (y(j) - y(i));
    };
    auto same_side = [](int s, int t) { return (s > 0 && t > 0) || (s < 0 && t < 0); };
    // Either diagonal's two halves sum to the quad's signed area, twice over
    // (shoelace), so three cross products give all four halves, exactly.
    const int a012 = area2(0, 1, 2), a023 = area2(0, 2, 3), a123 = area2(1, 2, 3), a130 = a012 + a023 - a123;
    const bool ok02 = same_side(a012, a023);
    const bool ok13 = same_side(a123, a130);
    bool use02;
    if (ok02 != ok13) {
        use02 = ok02;
    } else {
        auto len2 = [&](int i, int k) { return (x(k) - x(i)) * (x(k) - x(i)) + (y(k) - y(i)) * (y(k) - y(i)); };
        const int l02 = len2(0, 2), l13 = len2(1, 3);
        use02 = l02 != l13 ? l02 < l13 : std::min(pos[0], pos[2]) <= std::min(pos[1], pos[3]);
    }
    const int d = use02 ? 0 : 1;
    tri[0][0] = d, tri[0][1] = d + 1, tri[0][2] = (d + 2) % 4;
    tri[1][0] = d, tri[1][1] = (d + 2) % 4, tri[1][2] = (d + 3) % 4;
    return use02 ? (a012 != 0 || a023 != 0) : (a123 != 0 || a130 != 0);
}

}  // namespace

FFMFilter::FFMFilter(const MipMap& mip, const FilterOptions& opt)
    : mip_(mip), opt_(opt) {
    for (const auto& [a, b] : window_shapes(opt.M))
        shapes_.push_back({a, b, 1.0 / a, 1.0 / b, double(a) / b, double(b) / a});
    const Vec2 s0 = texel_scale(mip, 0);
    for (int l = 0; l < mip.levels(); ++l) {
        const Vec2 sl = texel_scale(mip, l);
        level_scale_.push_back({sl.x / s0.x, sl.y / s0.y});
    }
}

const WeightTable& FFMFilter::table(int shape) {
    const WeightTable* t = tables_[shape].load(std::memory_order_acquire);
    if (!t) {
        TableSpec spec;
        spec.M = opt_.M;
        spec.snapping = opt_.snapping;
        spec.a = shapes_[shape].a;
        spec.b = shapes_[shape].b;
        t = &TableCache::instance().get(spec);
        tables_[shape].store(t, std::memory_order_release);
    }
    return *t;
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
    const int top = mip_.levels() - 1;
    const int last = static_cast<int>(shapes_.size()) - 1;
    // shapes_[i] has a = 2^(i+1); floor(log2(a*) - 1) from the exponent alone.
    const int e = floor_log2(opt_.M * du / dv);
    const int i0 = std::clamp((e >= 0 ? e / 2 : (e - 1) / 2) - 1, 0, last), i1 = std::min(i0 + 1, last);

    const int n = i1 - i0 + 1;  // candidates: one where a* is off the end of the shapes

    // Eq 11's level of each candidate, and its aspect error. a and b are powers
    // of two, so du / a is du * (1 / a) bit for bit and (a dv) / (b du) is
    // (a / b) (dv / du): two divisions serve every candidate.
    const double rho = dv / du, inv_rho = 1 / rho;
    int level[2] = {0, 0};
    double aspect[2] = {0, 0};
    for (int k = 0; k < n; ++k) {
        const Shape& sh = shapes_[i0 + k];
        const double need = std::max(du * sh.inv_a, dv * sh.inv_b);
        level[k] = need > 1 ? std::min(ceil_log2(need), top) : 0;
        aspect[k] = std::max(sh.a_over_b * rho, sh.b_over_a * inv_rho);
    }
    auto choose = [&](int k, int l) {
        best.shape = i0 + k;
        best.a = shapes_[best.shape].a, best.b = shapes_[best.shape].b;
        best.level = l;
    };
    if (!fit) {
        int k = 0;
        if (n == 2 && (level[1] < level[0] || (level[1] == level[0] && aspect[1] < aspect[0]))) k = 1;
        choose(k, level[k]);
        return true;
    }
    // The finest level at which a candidate's window holds the snapped corners;
    // the corners are snapped once per level, whatever the shape. The search
    // starts at eq 11's level, where the unsnapped box fits the window, except
    // that rounding to the nearest grid corner (I) can shrink an extent by up
    // to a texel, so an I window one level finer may hold the snapped corners.
    // Never two: the extent doubles a level down and is over a/2 at eq 11's.
    const int slack = opt_.snapping == Snapping::Integer ? 1 : 0;
    for (int l = std::max(0, std::min(level[0], n == 2 ? level[1] : level[0]) - slack); l <= top; ++l) {
        const Snapped s = snap(q0, level_scale_[l], opt_.snapping);
        int k = -1;
        for (int c = 0; c < n; ++c)
            if (level[c] <= l + slack && fits(s, opt_.snapping, shapes_[i0 + c].a, shapes_[i0 + c].b) &&
                (k < 0 || aspect[c] < aspect[k]))
                k = c;
        if (k >= 0) {
            choose(k, l);
            place(s, opt_.snapping, best);
            return true;
        }
    }
    // Neither fits even at the top level (a footprint of many texture periods,
    // or a needle whose snapped extent outgrows the bracketing shapes): any
    // other shape that holds it there, before giving up.
    const Snapped s = snap(q0, level_scale_[top], opt_.snapping);
    for (int c = 0; c <= last; ++c)
        if (fits(s, opt_.snapping, shapes_[c].a, shapes_[c].b)) {
            best.shape = c;
            best.a = shapes_[c].a, best.b = shapes_[c].b;
            best.level = top;
            place(s, opt_.snapping, best);
            return true;
        }
    best.shape = -1;
    return false;
}

// ---- Filtering with table weights (eq 13) --------------------------------------------

namespace {

// Texel (x, y) of the window of level l whose lower-left is (x0, y0): read in
// place, for a window that lies inside the level, or with the wrap rules.
auto in_place_texels(const Level& lv, int x0, int y0) {
    const Color4* base = &lv.at(x0, y0);
    const int stride = lv.width;
    return [base, stride](int x, int y) -> const Color4& { return base[y * stride + x]; };
}
auto wrapped_texels(const MipMap& mip, int l, int x0, int y0) {
    return [&mip, l, x0, y0](int x, int y) { return mip.texel(l, x0 + x, y0 + y); };
}

// The mean of the w x h texels of level l whose lower-left is (x0, y0),
// weighted by weight(x, y) (window coordinates) over the positive weights and
// anchored at the first of them, so that a constant region comes back
// exactly. The anchor is found before the sum starts: a mean set up inside the
// loop kept its sums in scalar registers, stored one by one and read back as a
// vector at the end (a stall). The texels are read in place inside the level,
// else with the wrap rules; one loop, compiled for each. False, leaving color
// as it is, where no weight is positive; counts the positive ones into
// covered. (ffm_exact's window is the quad's bounding box, mostly uncovered
// where the quad is thin, so it skips what the quad does not cover; FFM's
// tables weigh their whole window, see weighted_window.)
template <class Weight>
bool window_mean(const MipMap& mip, int l, int x0, int y0, int w, int h, Weight&& weight, Color4& color,
                 int32_t& covered) {
    int first = 0;
    while (first < w * h && !(weight(first % w, first / w) > 0)) ++first;
    if (first == w * h) return false;
    auto weigh = [&](auto&& texel) {
        WeightedMean mean(texel(first % w, first / w));
        for (int y = first / w; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float c = weight(x, y);
                if (!(c > 0)) continue;
                mean.add(texel(x, y), c);
                ++covered;
            }
        return mean.mean();
    };
    const Level& lv = mip.level(l);
    color = lv.holds(x0, y0, w, h) ? weigh(in_place_texels(lv, x0, y0)) : weigh(wrapped_texels(mip, l, x0, y0));
    return true;
}

// Eq 13's weights W1 + W2 (M each; a triangle with no area has the zero
// vector) into w, as floats; returns their sum. Byte weights sum as integers,
// exactly, so the total is the same in any order; float weights sum in window
// order, as the mean below adds them.
template <int M, class W>
float sum_weights(const W* w1, const W* w2, float* w) {
    if constexpr (std::is_integral_v<W>) {
        int total = 0;
        for (int t = 0; t < M; ++t) {
            const int s = w1[t] + w2[t];
            w[t] = static_cast<float>(s);
            total += s;
        }
        return static_cast<float>(total);
    } else {
        float total = 0.f;
        for (int t = 0; t < M; ++t) total += (w[t] = w1[t] + w2[t]);
        return total;
    }
}

// The mean of an a x b window under weights w (row-major, summing to
// total > 0), anchored at texel `first`, the first whose weight is positive,
// as WeightedMean is: a constant region comes back exactly. Every texel of
// the window is read and weighed, zero weights included: a table's vector is
// zero on a third of a 4 x 4 window, and the loop with a branch per texel cost
// three times the instructions of the arithmetic. Adding 0 * d leaves a sum
// as it was (+0 stays +0), so the result is the one the skipping loop gave.
// A, B: a and b where they are compile-time constants (the loops then unroll),
// else 0.
template <int A, int B, class Texel>
Color4 weighted_window(int a, int b, const float* w, int first, float total, Texel&& texel) {
    const int width = A ? A : a, height = B ? B : b;
    const Color4 anchor = texel(first % width, first / width);
    Lanes4 sum = {0.f, 0.f, 0.f, 0.f};
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) sum = sum + (texel(x, y).v - anchor.v) * w[y * width + x];
    return {anchor.v + sum * (1.0f / total)};
}

// Calls f(std::integral_constant<int, a>{}) where a is a window width of M's
// shapes (2 .. M / 2); false, calling nothing, for any other a.
template <int M, class F>
bool with_width(int a, F&& f) {
    auto call = [&](auto width) {
        if constexpr (decltype(width)::value <= M / 2) {
            f(width);
            return true;
        }
        return false;
    };
    switch (a) {
        case 2: return call(std::integral_constant<int, 2>{});
        case 4: return call(std::integral_constant<int, 4>{});
        case 8: return call(std::integral_constant<int, 8>{});
        case 16: return call(std::integral_constant<int, 16>{});
        case 32: return call(std::integral_constant<int, 32>{});
    }
    return false;
}

// The window filtered with eq 13's weights; false where no weight is positive.
// Inside the level the rows are read in place, with M and the window's shape
// fixed at compile time; else (or for a shape M does not have) with the wrap
// rules.
template <int M, class W>
bool filter_window(const MipMap& mip, const FFMFilter::Plan& p, const W* w1, const W* w2, Color4& color) {
    float w[M];
    const float total = sum_weights<M>(w1, w2, w);
    if (!(total > 0)) return false;
    int first = 0;
    while (!(w[first] > 0)) ++first;
    const Level& lv = mip.level(p.level);
    if (lv.holds(p.x0, p.y0, p.a, p.b)) {
        const auto texel = in_place_texels(lv, p.x0, p.y0);
        const bool unrolled = with_width<M>(p.a, [&](auto width) {
            constexpr int A = decltype(width)::value;
            color = weighted_window<A, M / A>(A, M / A, w, first, total, texel);
        });
        if (unrolled) return true;
    }
    color = weighted_window<0, 0>(p.a, p.b, w, first, total, wrapped_texels(mip, p.level, p.x0, p.y0));
    return true;
}

// filter_window for the M of the batch (8, 16, 32 or 64).
template <class W>
bool filter_window(const MipMap& mip, const FFMFilter::Plan& p, const W* w1, const W* w2, int M, Color4& color) {
    switch (M) {
        case 8: return filter_window<8>(mip, p, w1, w2, color);
        case 16: return filter_window<16>(mip, p, w1, w2, color);
        case 32: return filter_window<32>(mip, p, w1, w2, color);
        default: return filter_window<64>(mip, p, w1, w2, color);
    }
}

// The texels the snapped corners span, from the window's lower-left: w + 1
// by h + 1. Texel mid-points (MS) stand for their texels; grid corners (I)
// bound them, so n + 1 positions span n texels (and one position, one texel).
struct Box2i {
    int x0, y0, w, h;
};
Box2i texel_span(const FFMFilter::Plan& p, Snapping snapping) {
    const int surplus = snap_positions(1, snapping) - 1;  // positions beyond the texels on an axis
    return {p.x0, p.y0, std::max(0, p.extent[0] - surplus), std::max(0, p.extent[1] - surplus)};
}

// The box over the texels of span at level l (Collapsed::Box).
Color4 span_box(const MipMap& mip, int l, const Box2i& span) {
    WeightedMean mean(mip.texel(l, span.x0, span.y0));
    for (int y = 0; y <= span.h; ++y)
        for (int x = 0; x <= span.w; ++x) mean.add(mip.texel(l, span.x0 + x, span.y0 + y), 1.f);
    return mean.mean();
}

// A quad taken as a thin trapezoid (q in level-l texels), for the footprints
// that snapping cannot resolve. Its midline is the longer bimedian (the segment
// joining the mid-points of two opposite edges, its ends), and its width across
// the midline is linear from one end's to the other's. Every choice is made on
// values that no relabelling of the corners changes, so what is computed from
// it is bit-identical for any labelling.
struct Midline {
    Vec2 from, to;         // end mid-points, from the one that sorts first (x, then y)
    double w_from, w_to;   // widths across the midline at its ends, times its length
    double length2;        // squared length

    explicit Midline(const Quad& q) {
        // Corners into locals first: the members written below could alias q
        // for all the compiler knows, which made it spill and reload them.
        const Quad corners = q;
        const Vec2* p = corners.p;
        // Mid-points as (a + b) / 2 and differences of them: the same bits
        // whichever corner comes first, and only negated by a change of orientation.
        const Vec2 m01 = (p[0] + p[1]) * 0.5, m23 = (p[2] + p[3]) * 0.5;
        const Vec2 m12 = (p[1] + p[2]) * 0.5, m30 = (p[3] + p[0]) * 0.5;
        const Vec2 d1 = m23 - m01, d2 = m30 - m12;
        const double len1 = dot(d1, d1), len2 = dot(d2, d2);
        // On equal lengths the bimedian whose sorted end points come first.
        const bool first = len1 != len2 ? len1 > len2 : segment_less(m01, m23, m12, m30);
        // The chosen bimedian's ends in sorted order; edge_a holds the end it
        // started from (the mid-point of p0 p1, or of p1 p2).
        Vec2 a = first ? m01 : m12, b = first ? m23 : m30;
        const bool swapped = lex_less(b, a);
        if (swapped) std::swap(a, b);
        // b - a is the chosen difference or its negation, exactly, and so is
        // its squared length.
        const Vec2 d = b - a;
        const Vec2 edge_a = first ? p[1] - p[0] : p[2] - p[1], edge_b = first ? p[3] - p[2] : p[0] - p[3];
        from = a, to = b;
        length2 = first ? len1 : len2;
        w_from = std::fabs(cross(swapped ? edge_b : edge_a, d));
        w_to = std::fabs(cross(swapped ? edge_a : edge_b, d));
    }
    // Whether the mean of the two ends' widths is below `width` texels.
    bool thinner_than(double width) const {
        const double sum = w_from + w_to;  // 2 x mean width x length
        return sum * sum < 4 * width * width * length2;
    }
};

// The mean of level l along the midline, weighted by the width (so a
// perspective needle's wide near end counts for more, as in its box mean);
// ends with no width, as a segment's, weigh length alone. A midline of no
// length gives the texel it lies in.
Sample midline_mean(const MipMap& mip, int l, const Midline& m, FilterPath path) {
    Sample r;
    r.level = static_cast<float>(l);
    r.path = path;
    const Vec2 from = m.from, to = m.to, d = to - from;
    // Inside the level the texels are read in place, else with the wrap rules.
    const Level& lv = mip.level(l);
    const bool inside = std::min(from.x, to.x) >= 0 && std::min(from.y, to.y) >= 0 &&
                        std::max(from.x, to.x) < lv.width && std::max(from.y, to.y) < lv.height;
    const int i0 = static_cast<int>(std::floor(from.x)), j0 = static_cast<int>(std::floor(from.y));
    const Color4 anchor = inside ? lv.at(i0, j0) : mip.texel(l, i0, j0);
    r.color = anchor;
    r.texels = 1;
    if (!(m.length2 > 0)) return r;
    // Widths relative to their sum, so that the weights sum to about one half
    // whatever the quad's size: a float weight of a quad 1e-15 texels wide
    // would underflow, and its mean with it.
    const double widths = m.w_from + m.w_to;
    const bool flat = !(widths > 0);
    const double w_from = flat ? 0.5 : m.w_from / widths, w_to = flat ? 0.5 : m.w_to / widths;
    const double inv_length2 = 1 / m.length2;
    WeightedMean mean(anchor);
    r.texels = 0;
    walk_segment(from, to, [&](int i, int j, Vec2 s, Vec2 e) {
        // The piece's ends as parameters along the midline, 0 at from, 1 at to.
        const double t0 = dot(s - from, d) * inv_length2, t1 = dot(e - from, d) * inv_length2;
        const double w = (t1 - t0) * (w_from + (w_to - w_from) * (0.5 * (t0 + t1)));
        ++r.texels;
        if (!(w > 0)) return;
        mean.add(inside ? lv.at(i, j) : mip.texel(l, i, j), static_cast<float>(w));
    });
    if (mean.weight() > 0) r.color = mean.mean();
    return r;
}

}  // namespace

Sample FFMFilter::execute(const Plan& p, const Quad& q0) {
    // Built where a footprint is tested for thinness, else only if it collapses.
    std::optional<Midline> midline;
    if (opt_.midline_width > 0) {
        midline.emplace(at_level(q0, p.level));
        if (midline->thinner_than(opt_.midline_width)) return midline_mean(mip_, p.level, *midline, FilterPath::FFMMidline);
    }
    Sample r;
    r.level = static_cast<float>(p.level);
    // Corners snapped onto one grid row or column have no area, and take the
    // collapsed path at once, without split()'s areas: a needle narrower than
    // a texel of its level, as most collapsed footprints are, snaps so.
    const bool one_line = p.extent[0] == 0 || p.extent[1] == 0;
    // Every corner in one texel (midpoint snapping): the quad collapses onto
    // that texel's centre, and its midline or box mean is that texel, so it is
    // read at once. A sixth of the grazing plane's pixels, mostly magnified.
    if (opt_.snapping == Snapping::Midpoint && p.extent[0] == 0 && p.extent[1] == 0) {
        r.color = mip_.texel(p.level, p.x0, p.y0);
        r.texels = 1;
        r.path = FilterPath::FFMCollapsed;
        return r;
    }
    int tri[2][3];
    const bool has_area = !one_line && split(p, tri);
    r.texels = opt_.M;
    r.path = FilterPath::FFM;
    if (has_area) {
        const WeightTable& t = table(p.shape);
        auto corners = [&](int k, int c) { return p.pos[tri[k][c]]; };
        // The same filter over byte or float weights.
        auto filter_with = [&](const auto& weights) {
            const auto* w1 = t.lookup(corners(0, 0), corners(0, 1), corners(0, 2), weights);
            const auto* w2 = t.lookup(corners(1, 0), corners(1, 1), corners(1, 2), weights);
            return filter_window(mip_, p, w1, w2, opt_.M, r.color);
        };
        if (opt_.weights == Weights::Byte ? filter_with(t.byte_weights) : filter_with(t.weights)) return r;
    }
    // Snapping took all the area (or, with byte weights, rounded it away).
    if (opt_.collapsed == Collapsed::Box) {
        const Box2i span = texel_span(p, opt_.snapping);
        r.color = span_box(mip_, p.level, span);
        r.texels = (span.w + 1) * (span.h + 1);
        r.path = FilterPath::FFMCollapsed;
        return r;
    }
    if (!midline) midline.emplace(at_level(q0, p.level));
    return midline_mean(mip_, p.level, *midline, FilterPath::FFMCollapsed);
}

namespace {

Quad to_level0(const MipMap& mip, const Quad& uv) {
    const Vec2 s = texel_scale(mip, 0);
    return uv.scaled(s.x, s.y);
}

Sample level_fallback(const MipMap& mip, const Footprint& fp) {
    Sample r = sample_trilinear(mip, fp);
    r.path = FilterPath::LevelFallback;
    return r;
}

}  // namespace

void FFMFilter::prefetch_window(const Plan& p) const {
    const Level& lv = mip_.level(p.level);
    if (lv.holds(p.x0, p.y0, p.a, p.b))
        for (int y = 0; y < p.b; ++y) {
            const Color4* row = &lv.at(p.x0, p.y0 + y);
            prefetch(row);
            prefetch(row + p.a - 1);
        }
}

void FFMFilter::prepare(Pending& next) const {
    next.q0 = to_level0(mip_, next.fp.uv);
    next.planned = plan(next.q0, true, next.plan);
    if (next.planned) prefetch_window(next.plan);
}

Sample FFMFilter::finish(const Pending& pending) {
    return pending.planned ? execute(pending.plan, pending.q0) : level_fallback(mip_, pending.fp);
}

// ---- Adaptive policy (section 3) -----------------------------------------------------

void FFMFilter::prepare_adaptive(AdaptivePending& next) const {
    using Step = AdaptivePending::Step;
    const Footprint& fp = next.fp;
    const Vec2 s = texel_scale(mip_, 0);
    const Vec2 r1 = fp.r1(), r2 = fp.r2();
    const Vec2 a{r1.x * s.x, r1.y * s.y}, b{r2.x * s.x, r2.y * s.y};
    next.la = length(a), next.lb = length(b);
    const double q = std::max(next.la, next.lb);
    // Smaller than a level-0 texel: bilinear at level 0.
    if (!(q > 1)) {
        next.step = Step::Bilinear;
        prefetch_bilinear(mip_, 0, fp.center());
        return;
    }
    // Near-isotropic: trilinear's square q x q is close to the true area.
    next.q0 = to_level0(mip_, fp.uv);
    const double area = polygon_area(next.q0.p, 4);
    if (q * q <= opt_.isotropy_limit * area) {
        next.step = Step::Trilinear;
        prepare_trilinear(mip_, next);
        return;
    }
    next.step = plan(next.q0, true, next.plan) ? Step::FFM : Step::Fallback;
    if (next.step == Step::FFM) prefetch_window(next.plan);
}

Sample FFMFilter::finish_adaptive(const AdaptivePending& pending) {
    using Step = AdaptivePending::Step;
    switch (pending.step) {
        case Step::Bilinear: return sample_bilinear(mip_, pending.fp);
        case Step::Trilinear: return finish_trilinear(mip_, pending);
        case Step::Fallback: return level_fallback(mip_, pending.fp);
        case Step::FFM: break;
    }
    const Quad& q0 = pending.q0;
    const Plan& one = pending.plan;
    const double la = pending.la, lb = pending.lb;
    // Level 0 has no finer level to reach: half the grazing plane's distorted
    // footprints stop here without planning two halves.
    if (opt_.two_windows && one.level > 0) {
        // Two windows (Fig. 6): halves cut across the longer pair of edges, each
        // filtered with its own M-texel window, when that reaches a finer level.
        const Vec2* p = q0.p;
        // Midpoints as (a + b) / 2, the same bits whichever corner comes first.
        const Vec2 m01 = (p[0] + p[1]) * 0.5, m32 = (p[3] + p[2]) * 0.5;
        const Vec2 m12 = (p[1] + p[2]) * 0.5, m03 = (p[0] + p[3]) * 0.5;
        // On equal lengths (mirror-image derivatives) the cut whose sorted
        // midpoint pair comes first (x, then y), so labels do not decide.
        Quad h[2];
        if (la != lb ? la > lb : !segment_less(m12, m03, m01, m32)) {
            h[0] = {{p[0], m01, m32, p[3]}};
            h[1] = {{m01, p[1], p[2], m32}};
        } else {
            h[0] = {{p[0], p[1], m12, m03}};
            h[1] = {{m03, m12, p[2], p[3]}};
        }
        Plan ph[2];
        // Each half must reach a finer level: the second is not planned when the first does not.
        auto finer = [&](int k) { return plan(h[k], true, ph[k]) && ph[k].level < one.level; };
        if (finer(0) && finer(1)) {
            const Sample s0 = execute(ph[0], h[0]), s1 = execute(ph[1], h[1]);
            const double a0 = polygon_area(h[0].p, 4), a1 = polygon_area(h[1].p, 4);
            const float f = a0 + a1 > 0 ? static_cast<float>(a1 / (a0 + a1)) : 0.5f;
            Sample r;
            r.color = lerp(s0.color, s1.color, f);
            r.level = s0.level + (s1.level - s0.level) * f;
            r.texels = s0.texels + s1.texels;
            r.path = FilterPath::FFMTwoWindows;
            return r;
        }
    }
    return execute(one, q0);
}

// ---- Exact coverage at FFM's level (beyond the paper) ----------------------------------

Sample FFMFilter::exact(const Footprint& fp) {
    const Quad q0 = to_level0(mip_, fp.uv);
    Plan p;
    if (!plan(q0, opt_.exact_window == ExactWindow::Fit, p)) return level_fallback(mip_, fp);
    const int level = p.level;
    // Canonical labels: the coverage sums then run in one order for every
    // labelling, so the result is bit-identical whatever the starting corner.
    const Quad q = at_level(canonical(q0), level);
    const QuadRegion region = quad_region(q);
    const Box box = q.bounds();
    if (region.empty(box.extent())) return edge_mean(mip_, level, q);
    const int x0 = static_cast<int>(std::floor(box.lo_x)), y0 = static_cast<int>(std::floor(box.lo_y));
    const int w = std::max(1, static_cast<int>(std::ceil(box.hi_x)) - x0);
    const int h = std::max(1, static_cast<int>(std::ceil(box.hi_y)) - y0);
    // Guard: at the top level a footprint many times the texture's size spans
    // more cells than a window should; trilinear's top level stands in.
    if (static_cast<int64_t>(w) * h > 4096) return level_fallback(mip_, fp);

    CoverageGrid grid(x0, y0, w, h);
    for (int l = 0; l < region.loops; ++l) grid.add_polygon(region.v[l], region.count[l]);
    grid.finish();

    Sample r;
    r.level = static_cast<float>(level);
    r.path = FilterPath::FFMExact;
    auto coverage = [&](int x, int y) { return static_cast<float>(grid.coverage(x, y)); };
    if (!window_mean(mip_, level, x0, y0, w, h, coverage, r.color, r.texels)) r.color = mip_.texel(level, x0, y0);
    return r;
}

// ---- The paper's border premise -------------------------------------------------------

uint8_t FFMFilter::paper_premise(const Footprint& fp) {
    Plan p;
    if (!plan(to_level0(mip_, fp.uv), true, p)) return 2;
    const WeightTable& t = table(p.shape);
    int tri[2][3];
    split(p, tri);
    for (auto& c : tri) {
        const int i = p.pos[c[0]], j = p.pos[c[1]], k = p.pos[c[2]];
        if (i == j || j == k || i == k) continue;  // no area: no lookup
        if (!paper_holds(t.spec, i, j, k)) return 1;
    }
    return 0;
}

}  // namespace ffmip
