// FFM's collapsed path (ffm.h): footprints whose snapped corners enclose no
// area, so the tables hold no weights for them (Collapsed), and footprints
// thinner than FilterOptions::midline_width.
#include <algorithm>
#include <cmath>

#include "coverage.h"
#include "ffm_internal.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS::ffm {

// ---- Collapsed::Box ------------------------------------------------------------------

namespace {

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

}  // namespace

Sample collapsed_box(const MipMap& mip, const FFMFilter::Plan& p, Snapping snapping) {
    const Box2i span = texel_span(p, snapping);
    Sample r;
    r.level = static_cast<float>(p.level);
    r.color = span_box(mip, p.level, span);
    r.texels = (span.w + 1) * (span.h + 1);
    r.path = FilterPath::FFMCollapsed;
    return r;
}

// ---- Collapsed::Midline and FilterOptions::midline_width ------------------------------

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
    // The pieces' ends as parameters along the midline, 0 at from, 1 at to. A
    // piece starts where the one before it ended (walk_segment), at the same
    // point, so its start's parameter is the one computed for that end.
    double t_end = dot(from - from, d) * inv_length2;
    // The walk once for texels read in place and once with the wrap rules, so
    // that no piece tests which.
    auto walk = [&](auto texel) {
        walk_segment(from, to, [&](int i, int j, Vec2 s, Vec2 e) {
            FFMIP_DCHECK(dot(s - from, d) * inv_length2 == t_end);
            const double t0 = t_end, t1 = dot(e - from, d) * inv_length2;
            t_end = t1;
            const double w = (t1 - t0) * (w_from + (w_to - w_from) * (0.5 * (t0 + t1)));
            ++r.texels;
            if (!(w > 0)) return;
            mean.add(texel(i, j), static_cast<float>(w));
        });
    };
    if (inside) walk([&](int i, int j) -> const Color4& { return lv.at(i, j); });
    else walk([&](int i, int j) { return mip.texel(l, i, j); });
    if (mean.weight() > 0) r.color = mean.mean();
    return r;
}

}  // namespace ffmip::FFMIP_ISA_NS::ffm

#include "isa_end.h"
