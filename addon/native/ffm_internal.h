// What the parts of FFM (ffm.h) share: texel access to a window, the level-0
// conversion and fallback, and the collapsed path's midline.
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>

#include "isa.h"
#include "check.h"
#include "ffm.h"
#include "prefetch.h"
#include "sampling.h"

namespace ffmip::FFMIP_ISA_NS {

// Inline: Plans::prefetch() and prefetch_adaptive() call it for every pixel.
inline void FFMFilter::prefetch_window(const Plan& p) const {
    const Level& lv = mip_.level(p.level);
    if (!worth_prefetching(lv)) return;
    // Every corner in one texel: that texel is all that execute() reads,
    // unless the footprint is thin enough for its midline, which lies in that
    // texel or next to it.
    if (one_texel(p)) {
        if (lv.holds(p.x0, p.y0, 1, 1)) prefetch(&lv.at(p.x0, p.y0));
        return;
    }
    if (lv.holds(p.x0, p.y0, p.a, p.b))
        for (int y = 0; y < p.b; ++y) {
            const Color4* row = &lv.at(p.x0, p.y0 + y);
            prefetch(row);
            prefetch(row + p.a - 1);
        }
}

inline void FFMFilter::prefetch_adaptive(const AdaptivePending& pending) const {
    using Step = AdaptivePending::Step;
    switch (pending.step) {
        case Step::Bilinear: return prefetch_bilinear(mip_, 0, pending.fp.center());
        case Step::Trilinear: return prefetch_trilinear(mip_, pending);
        case Step::FFM: return prefetch_window(pending.plan);
        case Step::Fallback: return;
    }
}

// Inline, with execute(): run_blocks (filter.cpp) calls finish() for every
// pixel, and a one-texel pixel is then done without a call. The fallback
// (trilinear, rare) and execute_window not, so that the common paths do not
// save and restore the registers they need.
inline Sample FFMFilter::finish(const Footprint& fp, bool planned, const Plan& p, const Quad& q0) {
    if (__builtin_expect(!planned, 0)) return fallback(fp);
    return execute(p, q0);
}

inline bool FFMFilter::one_texel(const Plan& p) const {
    return opt_.snapping == Snapping::Midpoint && p.extent[0] == 0 && p.extent[1] == 0;
}

inline Sample FFMFilter::texel_sample(const Plan& p) const {
    Sample r;
    r.level = static_cast<float>(p.level);
    r.color = mip_.texel(p.level, p.x0, p.y0);
    r.texels = 1;
    r.path = FilterPath::FFMCollapsed;
    return r;
}

// A midline_width takes the midline test first, in execute_window.
inline Sample FFMFilter::execute(const Plan& p, const Quad& q0) {
    if (!(opt_.midline_width > 0) && one_texel(p)) return texel_sample(p);
    return execute_window(p, q0);
}

}  // namespace ffmip::FFMIP_ISA_NS

namespace ffmip::FFMIP_ISA_NS::ffm {

// Texel (x, y) of the window of level l whose lower-left is (x0, y0): read in
// place, for a w x h window that lies inside the level, or with the wrap rules.
inline auto in_place_texels(const Level& lv, int x0, int y0, int w, int h) {
    FFMIP_DCHECK(lv.holds(x0, y0, w, h));
    const Color4* base = &lv.at(x0, y0);
    const int stride = lv.width;
    return [base, stride](int x, int y) -> const Color4& { return base[y * stride + x]; };
}
inline auto wrapped_texels(const MipMap& mip, int l, int x0, int y0) {
    return [&mip, l, x0, y0](int x, int y) { return mip.texel(l, x0 + x, y0 + y); };
}

// The footprint's UV corners in level-0 texels.
inline Quad to_level0(const MipMap& mip, const Quad& uv) {
    const Vec2 s = texel_scale(mip, 0);
    return uv.scaled(s.x, s.y);
}

// Trilinear, for a footprint that FFM's window holds at no level.
inline Sample level_fallback(const MipMap& mip, const Footprint& fp) {
    Sample r = sample_trilinear(mip, fp);
    r.path = FilterPath::LevelFallback;
    return r;
}

// ---- The collapsed path (ffm_collapsed.cpp) ---------------------------------------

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
Sample midline_mean(const MipMap& mip, int l, const Midline& m, FilterPath path);

// Collapsed::Box: the box mean over the texels the snapped corners of p span
// at p's level (FilterPath::FFMCollapsed).
Sample collapsed_box(const MipMap& mip, const FFMFilter::Plan& p, Snapping snapping);

}  // namespace ffmip::FFMIP_ISA_NS::ffm
