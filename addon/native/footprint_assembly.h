// Footprint assembly (Schilling, Knittel & Strasser 1996; paper eqs 6-7): the
// footprint, taken as the parallelogram of its derivative vectors, is covered
// by N trilinear probes stepped along its longer side.
//
// On a block of pixels (filter.cpp's run_blocks) in two steps: the plan works
// out each pixel's probe line (its centre, axis, N and level) in lanes, here,
// inlined into the block loop; the probes are taken per pixel
// (footprint_assembly.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "isa.h"
#include "footprint.h"
#include "mipmap.h"
#include "sample.h"
#include "simd.h"

namespace ffmip::FFMIP_ISA_NS {

// The filter a block's plans are given: the texture and the most probes a
// pixel may take (fa_max_probes, 1 to 1024).
struct FootprintAssembly {
    const MipMap& mip;
    int max_probes;

    // The mean of `probes` trilinear probes at level lambda (>= 0, within the
    // pyramid), probe k at center + axis ((k + 0.5) / probes - 0.5) in UV.
    Sample probe_mean(Vec2 center, Vec2 axis, double lambda, int probes) const;

    // std::round(std::log2(x)) for x > 1 whose mantissa lies near sqrt(2),
    // where the bits alone do not decide (round_log2 below).
    static int round_log2_near_half(double x);
};

// std::round(std::log2(x)) for x > 1 (infinity included) in lanes: x's
// exponent, plus one where its mantissa m passes sqrt(2) (log2 m > 1/2).
// Beyond 2^12 units of m's last place from sqrt(2), log2 x lies more than
// 2^-41 from the half-way point, far beyond std::log2's error (under one unit
// in the last place of a result below 1025), so both round alike; nearer,
// std::log2 decides, in the lanes of `use` that need it (the others' values
// are left unspecified).
template <int N>
FFMIP_LANES_INLINE simd::Vec<int64_t, N> round_log2(const simd::Vec<double, N>& x, const simd::Mask<N>& use) {
    using I = simd::Vec<int64_t, N>;
    using U = simd::Vec<uint64_t, N>;
    const U bits = (U)x;
    constexpr uint64_t kMantissa = (uint64_t{1} << 52) - 1, kSqrt2Mantissa = 0x6a09e667f3bcdULL;
    const I from_sqrt2 = (I)(bits & kMantissa) - static_cast<int64_t>(kSqrt2Mantissa);
    // x > 1: the sign bit is clear, so the shift leaves the biased exponent.
    // A comparison is -1 in the lanes where it holds.
    I k = ((I)(bits >> 52) - 1023) - (from_sqrt2 > 0);
    const simd::Mask<N> near = use & (from_sqrt2 >= -(1 << 12)) & (from_sqrt2 <= (1 << 12));
    if (simd::any<N>(near)) {
        for (int i = 0; i < N; ++i)
            if (near[i]) k[i] = FootprintAssembly::round_log2_near_half(x[i]);
    }
    return k;
}

// Each pixel's probe line, for a block of N pixels (N a multiple of
// simd::kDoubleLanes), structure of arrays: plan() works them out in lanes
// from footprints fp[0..N) as make_footprints leaves them, finish(k) takes
// pixel k's probes. The same bits per pixel as the scalar set-up: the same
// terms, each lane's branches taken as selects.
template <int N>
struct FootprintAssemblyPlans {
    double center_x[N], center_y[N];
    double axis_x[N], axis_y[N];  // the probe axis in UV
    double lambda[N];             // the level every probe reads
    int32_t probes[N];

    FFMIP_LANES_INLINE void plan(const FootprintAssembly& f, const Footprint* fp) {
        constexpr int L = simd::kDoubleLanes;
        using D = simd::Vec<double, L>;
        using I = simd::Vec<int64_t, L>;
        const Level& level0 = f.mip.level(0);
        const double sx = level0.width, sy = level0.height;
        const D max_probes = simd::splat<L>(static_cast<double>(f.max_probes));
        const double top = f.mip.levels() - 1;
        for (int g = 0; g < N; g += L) {
            const QuadLanes<L> q = load_quads<L>(&fp[g].uv.p[0].x, L);
            // Footprint::r1() and r2(), in UV and in level-0 texels (a, b).
            const D r1x = ((q.x[1] - q.x[0]) + (q.x[2] - q.x[3])) * 0.5, r1y = ((q.y[1] - q.y[0]) + (q.y[2] - q.y[3])) * 0.5;
            const D r2x = ((q.x[3] - q.x[0]) + (q.x[2] - q.x[1])) * 0.5, r2y = ((q.y[3] - q.y[0]) + (q.y[2] - q.y[1])) * 0.5;
            const D ax = r1x * sx, ay = r1y * sy, bx = r2x * sx, by = r2y * sy;

            // The axis the probes step along: the longer derivative vector. On
            // equal lengths a fixed rule (larger |x|, then larger |y|) so that
            // relabelling the corners picks the same axis; mirror images
            // (equal in all three) form a rhombus, whose long axis is its
            // longer diagonal.
            const D la = ax * ax + ay * ay, lb = bx * bx + by * by;
            const D abs_ax = simd::abs<L>(ax), abs_bx = simd::abs<L>(bx);
            const D abs_ay = simd::abs<L>(ay), abs_by = simd::abs<L>(by);
            const simd::Mask<L> mirror = (la == lb) & (abs_ax == abs_bx) & (abs_ay == abs_by);
            const D sum_x = ax + bx, sum_y = ay + by, diff_x = ax - bx, diff_y = ay - by;
            const D l_sum = sum_x * sum_x + sum_y * sum_y, l_diff = diff_x * diff_x + diff_y * diff_y;
            const simd::Mask<L> use_sum = l_sum >= l_diff;
            const simd::Mask<L> use_a = la != lb ? la > lb : (abs_ax != abs_bx ? abs_ax > abs_bx : abs_ay > abs_by);
            const D long2 = mirror ? (use_sum ? l_sum : l_diff) : (use_a ? la : lb);
            D long_len;
            for (int i = 0; i < L; ++i) long_len[i] = std::sqrt(long2[i]);
            const D axis_x_ = mirror ? (use_sum ? r1x + r2x : r1x - r2x) : (use_a ? r1x : r2x);
            const D axis_y_ = mirror ? (use_sum ? r1y + r2y : r1y - r2y) : (use_a ? r1y : r2y);

            // Width across the long side: the parallelogram's area over its length.
            const D zero = simd::splat<L>(0.0), one = simd::splat<L>(1.0);
            const D width = long_len > 0 ? simd::abs<L>(ax * by - ay * bx) / long_len : zero;

            // N: the side ratio rounded to a power of two (in log2), at most
            // max_probes (2^k exact in a double, and 2^30 above any max_probes).
            const simd::Mask<L> ratio = (width > 0) & (long_len > width);
            const I k = round_log2<L>(long_len / width, ratio);
            const I k30 = simd::splat<L>(int64_t{30});
            const D pow2 = (D)(((k < k30 ? k : k30) + 1023) << 52);
            const simd::Mask<L> needle = (width == 0) & (long_len > 1);  // as many probes as allowed
            const D n = ratio ? simd::min<L>(pow2, max_probes) : (needle ? max_probes : one);
            const D probe = simd::max<L>(width, long_len / n);

            // Every probe is trilinear at lambda (the same one level or two).
            D lambdas = zero;
            for (int i = 0; i < L; ++i)
                if (probe[i] > 1) lambdas[i] = std::min(std::log2(probe[i]), top);

            const Vec2Lanes<L> c = centers<L>(q);
            simd::store<L>(center_x + g, c.x);
            simd::store<L>(center_y + g, c.y);
            simd::store<L>(axis_x + g, axis_x_);
            simd::store<L>(axis_y + g, axis_y_);
            simd::store<L>(lambda + g, lambdas);
            simd::store<L>(probes + g, __builtin_convertvector(n, simd::Vec<int32_t, L>));
        }
    }
    void prefetch(const FootprintAssembly&, int) const {}
    Sample finish(const FootprintAssembly& f, int k) const {
        return f.probe_mean({center_x[k], center_y[k]}, {axis_x[k], axis_y[k]}, lambda[k], probes[k]);
    }
};

}  // namespace ffmip::FFMIP_ISA_NS
