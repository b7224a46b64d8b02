// Footprint assembly's probes (footprint_assembly.h plans their line per
// pixel, in lanes).
#include "footprint_assembly.h"

#include <algorithm>
#include <cmath>

#include "sampling.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS {

int FootprintAssembly::round_log2_near_half(double x) { return static_cast<int>(std::round(std::log2(x))); }

namespace {

constexpr int L = simd::kDoubleLanes;
using D = simd::Vec<double, L>;

// The cells of a lane group of probes at one level (bilinear_cells), and
// the lanes in `probe` whose cells cross the level's edge.
FFMIP_LANES_INLINE simd::Mask<L> probe_cells(const Level& lv, const Vec2Lanes<L>& uv, BilinearCells<L>& cells,
                                            const simd::Mask<L>& probe) {
    const D w = simd::splat<L>(static_cast<double>(lv.width)), h = simd::splat<L>(static_cast<double>(lv.height));
    return probe & ~bilinear_cells<L>(w, h, uv, cells, 0);
}

// Probe i of a group whose cells are planned (fine's, and coarse's where
// blend), where one may cross its level's edge.
FFMIP_LANES_INLINE Color4 probe_wrapped(const MipMap& mip, const Level& fine, const Level& coarse, bool blend, float f,
                                        const BilinearCells<L>* cells, int i) {
    const Color4 c = bilinear_value(mip, fine, cells[0].cell(i));
    return blend ? lerp(c, bilinear_value(mip, coarse, cells[1].cell(i)), f) : c;
}

// Out of line, so that the loop over inside cells keeps its values in
// registers across no call: such a group's probe 0, and its lanes from .. n
// added to mean.
__attribute__((noinline)) Color4 first_wrapped(const MipMap& mip, const Level& fine, const Level& coarse, bool blend,
                                               float f, const BilinearCells<L>* cells) {
    return probe_wrapped(mip, fine, coarse, blend, f, cells, 0);
}
__attribute__((noinline)) void add_wrapped(const MipMap& mip, const Level& fine, const Level& coarse, bool blend, float f,
                                           const BilinearCells<L>* cells, int from, int n, WeightedMean& mean) {
    for (int i = from; i < n; ++i) mean.add(probe_wrapped(mip, fine, coarse, blend, f, cells, i), 1.f);
}

}  // namespace

Sample FootprintAssembly::probe_mean(Vec2 center, Vec2 axis, double lambda, int probes) const {
    // Every probe is trilinear_at at lambda: the same one level, or the same
    // two blended by f, and the same texel count.
    const int l = static_cast<int>(lambda);  // lambda >= 0: truncation is floor
    const float f = static_cast<float>(lambda - l);
    const bool blend = f != 0.f && l + 1 < mip.levels();
    const Level& fine = mip.level(l);
    const Level& coarse = mip.level(blend ? l + 1 : l);
    Sample r;
    r.path = FilterPath::FootprintAssembly;
    r.level = static_cast<float>(lambda);
    r.texels = probes * (blend ? 8 : 4);

    // Probe k's UV point is center + axis ((k + 0.5) / N - 0.5): plan(g)
    // finds the cells of probes g .. g + L - 1 (some maybe past N) in lanes,
    // at both levels, and whether some probe's cell crosses its level's edge.
    D lane;
    for (int i = 0; i < L; ++i) lane[i] = i;
    BilinearCells<L> cells[2];
    auto plan = [&](int g) {
        const D t = ((lane + static_cast<double>(g)) + 0.5) / static_cast<double>(probes) - 0.5;
        const Vec2Lanes<L> uv{center.x + axis.x * t, center.y + axis.y * t};
        const simd::Mask<L> probe = lane < static_cast<double>(probes - g);
        simd::Mask<L> crossing = probe_cells(fine, uv, cells[0], probe);
        if (blend) crossing |= probe_cells(coarse, uv, cells[1], probe);
        return simd::any<L>(crossing);
    };
    // The probe in lane i of a group planned inside both levels.
    auto inside_at = [&](int i) {
        const Color4 c = bilinear_inside(fine, cells[0].cell(i));
        return blend ? lerp(c, bilinear_inside(coarse, cells[1].cell(i)), f) : c;
    };
    // Adds lanes from .. of group g.
    auto add_group = [&](WeightedMean& mean, int from, int g, bool crossing) {
        const int n = std::min(L, probes - g);
        if (crossing) return add_wrapped(mip, fine, coarse, blend, f, cells, from, n, mean);
        for (int i = from; i < n; ++i) mean.add(inside_at(i), 1.f);
    };
    const bool crossing = plan(0);
    const Color4 first = crossing ? first_wrapped(mip, fine, coarse, blend, f, cells) : inside_at(0);
    WeightedMean mean(first);  // the first probe anchors the mean
    mean.add(first, 1.f);
    add_group(mean, 1, 0, crossing);
    for (int g = L; g < probes; g += L) add_group(mean, 0, g, plan(g));
    r.color = mean.mean();
    return r;
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
