// Elliptical weighted average (Greene & Heckbert 1986) with Gaussian weights,
// after pbrt-v4's MIPMap::EWA: the ellipse spanned by the derivative vectors,
// its anisotropy capped, filtered in the two levels around its minor axis.
#include <algorithm>
#include <array>
#include <cmath>

#include "sampling.h"

namespace ffmip {

namespace {

constexpr int kLutSize = 128;
constexpr double kAlpha = 2.0;  // Gaussian falloff, as pbrt

// exp(-alpha r^2) - exp(-alpha) at r^2 = k / kLutSize: zero at the ellipse's rim.
const std::array<float, kLutSize>& gaussian_lut() {
    static const std::array<float, kLutSize> lut = [] {
        std::array<float, kLutSize> t{};
        for (int k = 0; k < kLutSize; ++k)
            t[k] = static_cast<float>(std::exp(-kAlpha * k / kLutSize) - std::exp(-kAlpha));
        return t;
    }();
    return lut;
}

Color4 ewa_level(const MipMap& mip, int l, Vec2 uv, Vec2 d0, Vec2 d1, int32_t& texels) {
    const Vec2 s = texel_scale(mip, l);
    const double cx = uv.x * s.x - 0.5, cy = uv.y * s.y - 0.5;
    d0 = {d0.x * s.x, d0.y * s.y};
    d1 = {d1.x * s.x, d1.y * s.y};
    // Ellipse coefficients; the +1 keeps at least a texel's width.
    double A = d0.y * d0.y + d1.y * d1.y + 1;
    double B = -2 * (d0.x * d0.y + d1.x * d1.y);
    double C = d0.x * d0.x + d1.x * d1.x + 1;
    const double inv_f = 1 / (A * C - B * B * 0.25);
    A *= inv_f, B *= inv_f, C *= inv_f;
    const double det = -B * B + 4 * A * C, inv_det = 1 / det;
    const double u_half = 2 * inv_det * std::sqrt(std::max(0.0, det * C));
    const double v_half = 2 * inv_det * std::sqrt(std::max(0.0, det * A));
    const int s0 = static_cast<int>(std::ceil(cx - u_half)), s1 = static_cast<int>(std::floor(cx + u_half));
    const int t0 = static_cast<int>(std::ceil(cy - v_half)), t1 = static_cast<int>(std::floor(cy + v_half));

    const auto& lut = gaussian_lut();
    const int ci = static_cast<int>(std::lround(cx)), cj = static_cast<int>(std::lround(cy));
    WeightedMean mean(mip.texel(l, ci, cj));
    for (int it = t0; it <= t1; ++it) {
        const double tt = it - cy;
        for (int is = s0; is <= s1; ++is) {
            const double ss = is - cx;
            const double r2 = A * ss * ss + B * ss * tt + C * tt * tt;
            if (r2 >= 1) continue;
            ++texels;
            mean.add(mip.texel(l, is, it), lut[std::min(static_cast<int>(r2 * kLutSize), kLutSize - 1)]);
        }
    }
    if (mean.weight() > 0) return mean.mean();
    return bilinear_at(mip, l, uv, texels);
}

}  // namespace

Sample sample_ewa(const MipMap& mip, const Footprint& fp, double max_anisotropy) {
    const Vec2 s0 = texel_scale(mip, 0);
    Vec2 major = fp.r1(), minor = fp.r2();
    auto len0 = [&](Vec2 d) { return length({d.x * s0.x, d.y * s0.y}); };
    if (len0(major) < len0(minor)) std::swap(major, minor);
    double major_len = len0(major), minor_len = len0(minor);

    // Cap the anisotropy by widening the minor axis, as pbrt does.
    if (minor_len > 0 && minor_len * max_anisotropy < major_len) {
        const double grow = major_len / (minor_len * max_anisotropy);
        minor = minor * grow;
        minor_len *= grow;
    }
    if (!(minor_len > 0) && major_len > 0) {
        // A needle: give it the narrowest width the anisotropy cap allows.
        minor = Vec2{-major.y, major.x} * (1.0 / max_anisotropy);
        minor_len = len0(minor);
    }
    const Vec2 center = fp.center();
    Sample r;
    r.path = FilterPath::EWA;
    if (!(minor_len > 0)) {  // a point
        r.color = bilinear_at(mip, 0, center, r.texels);
        r.path = FilterPath::Bilinear;
        return r;
    }
    const double lambda = std::clamp(std::log2(minor_len), 0.0, static_cast<double>(mip.levels() - 1));
    const int l = static_cast<int>(std::floor(lambda));
    const float f = static_cast<float>(lambda - l);
    r.level = static_cast<float>(lambda);
    const Color4 fine = ewa_level(mip, l, center, major, minor, r.texels);
    r.color = (f == 0.f || l + 1 >= mip.levels()) ? fine
                                                  : lerp(fine, ewa_level(mip, l + 1, center, major, minor, r.texels), f);
    return r;
}

}  // namespace ffmip
