// Footprint assembly (Schilling, Knittel & Strasser 1996; paper eqs 6-7): the
// footprint, taken as the parallelogram of its derivative vectors, is covered
// by N trilinear probes stepped along its longer side.
#include <algorithm>
#include <cmath>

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
        const double n = std::exp2(std::round(std::log2(long_len / width)));
        probes = static_cast<int>(std::min<double>(n, max_probes));
    } else if (width == 0 && long_len > 1) {
        probes = max_probes;  // a needle: as many probes as allowed
    }
    const double probe = std::max(width, long_len / probes);
    const double lambda = probe > 1 ? std::min(std::log2(probe), static_cast<double>(mip.levels() - 1)) : 0.0;

    Sample r;
    r.path = FilterPath::FootprintAssembly;
    r.level = static_cast<float>(lambda);
    const Vec2 center = fp.center();
    auto probe_at = [&](int k) {
        return trilinear_at(mip, lambda, center + axis_uv * ((k + 0.5) / probes - 0.5), r.texels);
    };
    const Color4 first = probe_at(0);
    WeightedMean mean(first);
    mean.add(first, 1.f);
    for (int k = 1; k < probes; ++k) mean.add(probe_at(k), 1.f);
    r.color = mean.mean();
    return r;
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
