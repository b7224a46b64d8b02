// FFM's window and its tables (ffm.h): the snapped quad split into two
// triangles, their coverage vectors looked up, and the window filtered with
// their sum (eq 13); a planned pixel's finish().
#include <algorithm>
#include <cstdint>
#include <optional>
#include <type_traits>

#include "ffm_internal.h"
#include "simd.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS {

using namespace ffm;

namespace {

// ---- The snapped quad as two triangles ------------------------------------------------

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

// ---- Eq 13: the window under the triangles' weights ------------------------------------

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
// zero on much of its window, and a branch per texel would cost more than the
// arithmetic it skips. Adding 0 * d leaves a sum as it was (+0 stays +0), so
// the result is the one the skipping loop gave.
// A, B: a and b where they are compile-time constants (the loops then unroll),
// else 0.
template <int A, int B, class Texel>
Color4 weighted_window(int a, int b, const float* w, int first, float total, Texel&& texel) {
    const int width = A ? A : a, height = B ? B : b;
    const Color4 anchor = texel(first % width, first / width);
    Lanes4 sum = {0.f, 0.f, 0.f, 0.f};
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
    if constexpr (A > 0 && A % 2 == 0 && (A * B) % 8 == 0 && std::is_reference_v<decltype(texel(0, 0))>) {
        // Rows in place: two neighbours' differences and products in one
        // 8-float register (A even, so a pair never straddles a row), their
        // weights spread from eight loaded at once; the sum still adds
        // texel by texel in window order, as below.
        using V8 = simd::Vec<float, 8>;
        const V8 anchor2 = __builtin_shufflevector(anchor.v, anchor.v, 0, 1, 2, 3, 0, 1, 2, 3);
        for (int t = 0; t < A * B; t += 8) {
            const V8 w8 = simd::load<8>(w + t);
            auto pair = [&](int u, auto spread) {
                const V8 d = simd::load<8>(&texel(u % A, u / A).v[0]) - anchor2;
                const V8 p = d * spread;
                sum = sum + __builtin_shufflevector(p, p, 0, 1, 2, 3);
                sum = sum + __builtin_shufflevector(p, p, 4, 5, 6, 7);
            };
            pair(t, __builtin_shufflevector(w8, w8, 0, 0, 0, 0, 1, 1, 1, 1));
            pair(t + 2, __builtin_shufflevector(w8, w8, 2, 2, 2, 2, 3, 3, 3, 3));
            pair(t + 4, __builtin_shufflevector(w8, w8, 4, 4, 4, 4, 5, 5, 5, 5));
            pair(t + 6, __builtin_shufflevector(w8, w8, 6, 6, 6, 6, 7, 7, 7, 7));
        }
        return {anchor.v + sum * (1.0f / total)};
    }
#endif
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
    static_assert(M <= 64, "a table's zero vector and the weights below hold 64 texels at most");
    FFMIP_DCHECK(p.a * p.b == M);
    float w[M];
    const float total = sum_weights<M>(w1, w2, w);
    if (!(total > 0)) return false;
    int first = 0;
    while (!(w[first] > 0)) ++first;
    const Level& lv = mip.level(p.level);
    if (lv.holds(p.x0, p.y0, p.a, p.b)) {
        const auto texel = in_place_texels(lv, p.x0, p.y0, p.a, p.b);
        const bool unrolled = with_width<M>(p.a, [&](auto width) {
            constexpr int A = decltype(width)::value;
            color = weighted_window<A, M / A>(A, M / A, w, first, total, texel);
        });
        if (unrolled) return true;
    }
    // Across an edge, with the wrap rules (mip.texel's), each column and row
    // wrapped once rather than at every texel: -1 where Black leaves it outside.
    // All M / 2 of each (the most a shape has), so that every entry is set.
    FFMIP_DCHECK(p.a <= M / 2 && p.b <= M / 2);
    int column[M / 2], row[M / 2];
    auto wrapped = [](int i, int n, Wrap wrap) { return wrap_index(i, n, wrap) ? i : -1; };
    for (int x = 0; x < M / 2; ++x) column[x] = wrapped(p.x0 + x, lv.width, mip.wrap_u());
    for (int y = 0; y < M / 2; ++y) row[y] = wrapped(p.y0 + y, lv.height, mip.wrap_v());
    color = weighted_window<0, 0>(p.a, p.b, w, first, total, [&](int x, int y) {
        return column[x] < 0 || row[y] < 0 ? Color4{} : lv.at(column[x], row[y]);
    });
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

}  // namespace

// ---- Tables, one pixel, and a planned pixel's finish ---------------------------------

const WeightTable& FFMFilter::table(int shape) {
    FFMIP_DCHECK(shape >= 0 && shape < static_cast<int>(shapes_.size()));
    if (const WeightTable* t = tables_[shape].load(std::memory_order_acquire)) return *t;
    TableSpec spec;
    spec.M = opt_.M;
    spec.snapping = opt_.snapping;
    spec.a = shapes_[shape].a;
    spec.b = shapes_[shape].b;
    std::shared_ptr<const WeightTable> t = TableCache::instance().get(spec);
    // Two threads may both have fetched it (the same table, or equal ones if
    // the cache was cleared in between): the first kept serves the batch.
    std::lock_guard<std::mutex> lock(held_mutex_);
    if (!held_[shape]) {
        held_[shape] = std::move(t);
        tables_[shape].store(held_[shape].get(), std::memory_order_release);
    }
    return *held_[shape];
}

Sample FFMFilter::execute_window(const Plan& p, const Quad& q0) {
    if (opt_.midline_width > 0) {
        const Midline midline(at_level(q0, p.level));
        if (midline.thinner_than(opt_.midline_width)) return midline_mean(mip_, p.level, midline, FilterPath::FFMMidline);
        if (one_texel(p)) return texel_sample(p);
    }
    Sample r;
    r.level = static_cast<float>(p.level);
    // Corners snapped onto one grid row or column have no area, and take the
    // collapsed path at once, without split()'s areas: a needle narrower than
    // a texel of its level, as most collapsed footprints are, snaps so.
    const bool one_line = p.extent[0] == 0 || p.extent[1] == 0;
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
    if (opt_.collapsed == Collapsed::Box) return collapsed_box(mip_, p, opt_.snapping);
    return midline_mean(mip_, p.level, Midline(at_level(q0, p.level)), FilterPath::FFMCollapsed);
}

__attribute__((noinline)) Sample FFMFilter::fallback(const Footprint& fp) const { return level_fallback(mip_, fp); }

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

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
