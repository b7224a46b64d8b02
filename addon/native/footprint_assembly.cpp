// Footprint assembly's probes (footprint_assembly.h plans their line per
// pixel, in lanes).
#include "footprint_assembly.h"

#include <cmath>

#include "sampling.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS {

namespace {

// bilinear_in's value, without its texel count (the caller counts a pixel's
// texels at once): the cell inside its level the common case.
inline Color4 bilinear_value(const MipMap& mip, const Level& lv, const BilinearCell& cell) {
    int32_t texels = 0;
    return cell.inside(lv) ? bilinear_inside(lv, cell) : bilinear_in(mip, lv, cell, texels);
}

}  // namespace

int FootprintAssembly::round_log2_near_half(double x) { return static_cast<int>(std::round(std::log2(x))); }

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

    // Probe k's UV point is center + axis ((k + 0.5) / N - 0.5); plan(k)
    // finds the cells of probes k .. k + L - 1 (some maybe past N) in lanes,
    // at both levels.
    constexpr int L = simd::kDoubleLanes;
    using D = simd::Vec<double, L>;
    D lane;
    for (int i = 0; i < L; ++i) lane[i] = i;
    BilinearCells<L> cells[2];
    auto plan = [&](int k) {
        const D t = ((lane + static_cast<double>(k)) + 0.5) / static_cast<double>(probes) - 0.5;
        const Vec2Lanes<L> uv{center.x + axis.x * t, center.y + axis.y * t};
        auto cells_in = [&](const Level& lv, BilinearCells<L>& c) {
            bilinear_cells<L>(simd::splat<L>(static_cast<double>(lv.width)), simd::splat<L>(static_cast<double>(lv.height)),
                              uv, c, 0);
        };
        cells_in(fine, cells[0]);
        if (blend) cells_in(coarse, cells[1]);
    };
    // The probe in lane i of the planned group.
    auto probe_at = [&](int i) {
        const Color4 c = bilinear_value(mip, fine, cells[0].cell(i));
        return blend ? lerp(c, bilinear_value(mip, coarse, cells[1].cell(i)), f) : c;
    };
    plan(0);
    const Color4 first = probe_at(0);
    WeightedMean mean(first);
    mean.add(first, 1.f);
    for (int k = 1; k < probes; ++k) {
        if (k % L == 0) plan(k);
        mean.add(probe_at(k % L), 1.f);
    }
    r.color = mean.mean();
    return r;
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
