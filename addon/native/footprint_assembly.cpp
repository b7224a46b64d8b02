// Footprint assembly (Schilling, Knittel & Strasser 1996; paper eqs 6-7): the
// footprint, taken as the parallelogram of its derivative vectors, is covered
// by N trilinear probes stepped along its longer side.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "sampling.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS {

namespace {

// The axis the probes step along, in UV: the longer derivative vector. On
// equal lengths a fixed rule (larger |x|, then larger |y|) so that relabelling
// the corners picks the same axis; mirror images (equal in all three) form a
// rhombus, whose long axis is its longer diagonal.
Vec2 probe_axis(Vec2 a, Vec2 b, Vec2 a_uv, Vec2 b_uv, double& axis_len) {
    const double la = dot(a, a), lb = dot(b, b);
    const double ax = std::fabs(a.x), bx = std::fabs(b.x), ay = std::fabs(a.y), by = std::fabs(b.y);
    if (la == lb && ax == bx && ay == by) {
        const Vec2 sum = a + b, diff = a - b;
        const bool use_sum = dot(sum, sum) >= dot(diff, diff);
        axis_len = length(use_sum ? sum : diff);
        return use_sum ? a_uv + b_uv : a_uv - b_uv;
    }
    const bool use_a = la != lb ? la > lb : (ax != bx ? ax > bx : ay > by);
    axis_len = std::sqrt(use_a ? la : lb);
    return use_a ? a_uv : b_uv;
}

// std::round(std::log2(x)) for x > 1, infinity included: x's exponent, plus
// one where its mantissa m passes sqrt(2) (log2 m > 1/2). Beyond 2^12 units
// of m's last place from sqrt(2), log2 x lies more than 2^-41 from the
// half-way point, far beyond std::log2's error (under one unit in the last
// place of a result below 1025), so both round alike; nearer, std::log2 decides.
int round_log2(double x) {
    uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    constexpr uint64_t kMantissa = (uint64_t{1} << 52) - 1, kSqrt2Mantissa = 0x6a09e667f3bcdULL;
    const int64_t from_sqrt2 = static_cast<int64_t>(bits & kMantissa) - static_cast<int64_t>(kSqrt2Mantissa);
    if (from_sqrt2 >= -(1 << 12) && from_sqrt2 <= (1 << 12)) return static_cast<int>(std::round(std::log2(x)));
    return static_cast<int>(bits >> 52) - 1023 + (from_sqrt2 > 0);
}

// bilinear_in's value, without its texel count (the caller counts a pixel's
// texels at once): the cell inside its level the common case.
inline Color4 bilinear_value(const MipMap& mip, const Level& lv, const BilinearCell& cell) {
    int32_t texels = 0;
    return cell.inside(lv) ? bilinear_inside(lv, cell) : bilinear_in(mip, lv, cell, texels);
}

}  // namespace

Sample sample_footprint_assembly(const MipMap& mip, const Footprint& fp, int max_probes) {
    const Vec2 s = texel_scale(mip, 0);
    const Vec2 r1 = fp.r1(), r2 = fp.r2();
    const Vec2 a{r1.x * s.x, r1.y * s.y}, b{r2.x * s.x, r2.y * s.y};  // level-0 texels
    double long_len;
    const Vec2 axis_uv = probe_axis(a, b, r1, r2, long_len);
    // Width across the long side: the parallelogram's area over its length.
    const double width = long_len > 0 ? std::fabs(cross(a, b)) / long_len : 0.0;

    // N: the side ratio rounded to a power of two (in log2), at most max_probes.
    int probes = 1;
    if (width > 0 && long_len > width) {
        const int k = round_log2(long_len / width);  // >= 0
        probes = k < 30 ? std::min(1 << k, max_probes) : max_probes;
    } else if (width == 0 && long_len > 1) {
        probes = max_probes;  // a needle: as many probes as allowed
    }
    const double probe = std::max(width, long_len / probes);
    const double lambda = probe > 1 ? std::min(std::log2(probe), static_cast<double>(mip.levels() - 1)) : 0.0;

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

    // Probe k's UV point is center + axis_uv ((k + 0.5) / N - 0.5); plan(k)
    // finds the cells of probes k .. k + L - 1 (some maybe past N) in lanes,
    // at both levels.
    constexpr int L = simd::kDoubleLanes;
    using D = simd::Vec<double, L>;
    D lane;
    for (int i = 0; i < L; ++i) lane[i] = i;
    const Vec2 center = fp.center();
    BilinearCells<L> cells[2];
    auto plan = [&](int k) {
        const D t = ((lane + static_cast<double>(k)) + 0.5) / static_cast<double>(probes) - 0.5;
        const Vec2Lanes<L> uv{center.x + axis_uv.x * t, center.y + axis_uv.y * t};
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
