// ffm_exact (beyond the paper; ffm.h): FFM's level and window, with the exact
// coverage of the unsnapped quad in place of the tables' snapped triangles.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "coverage.h"
#include "ffm_internal.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS {

using namespace ffm;

namespace {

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
    // The first positive weight in row-major order, at (fx, fy); by rows and
    // columns, as the sum runs, without a division per texel.
    int fx = 0, fy = 0;
    auto find_first = [&] {
        for (fy = 0; fy < h; ++fy)
            for (fx = 0; fx < w; ++fx)
                if (weight(fx, fy) > 0) return true;
        return false;
    };
    if (!find_first()) return false;
    auto weigh = [&](auto&& texel) {
        WeightedMean mean(texel(fx, fy));
        for (int y = fy; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float c = weight(x, y);
                if (!(c > 0)) continue;
                mean.add(texel(x, y), c);
                ++covered;
            }
        return mean.mean();
    };
    const Level& lv = mip.level(l);
    color = lv.holds(x0, y0, w, h) ? weigh(in_place_texels(lv, x0, y0, w, h)) : weigh(wrapped_texels(mip, l, x0, y0));
    return true;
}

}  // namespace

Sample FFMFilter::exact(const Footprint& fp, bool planned, const Plan& p, const Quad& q0) {
    if (!planned) return level_fallback(mip_, fp);
    const int level = p.level;
    // fp.uv is in canonical labels (make_footprints): the coverage sums run
    // in one order for every labelling, so the result is bit-identical
    // whatever the starting corner.
    const Quad q = at_level(q0, level);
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
    for (int l = 0; l < region.loops; ++l) grid.add_polygon(region.v[l], region.count[l], region.area2[l]);
    grid.finish();

    Sample r;
    r.level = static_cast<float>(level);
    r.path = FilterPath::FFMExact;
    auto coverage = [&](int x, int y) { return static_cast<float>(grid.coverage(x, y)); };
    if (!window_mean(mip_, level, x0, y0, w, h, coverage, r.color, r.texels)) r.color = mip_.texel(level, x0, y0);
    return r;
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
