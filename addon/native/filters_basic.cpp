// Point, bilinear and trilinear sampling.
#include <algorithm>
#include <cmath>

#include "filters.h"

namespace ffmip {

Vec2 texel_scale(const MipMap& mip, int l) {
    const Level& lv = mip.level(l);
    return {static_cast<double>(lv.width), static_cast<double>(lv.height)};
}

Color4 bilinear_at(const MipMap& mip, int l, Vec2 uv, int32_t& texels) {
    const Vec2 s = texel_scale(mip, l);
    // Texel centres sit at half-integers: shift so they land on integers.
    const double x = uv.x * s.x - 0.5, y = uv.y * s.y - 0.5;
    const double fx = std::floor(x), fy = std::floor(y);
    const int i = static_cast<int>(fx), j = static_cast<int>(fy);
    const float tx = static_cast<float>(x - fx), ty = static_cast<float>(y - fy);
    texels += 4;
    const Color4 bottom = lerp(mip.texel(l, i, j), mip.texel(l, i + 1, j), tx);
    const Color4 top = lerp(mip.texel(l, i, j + 1), mip.texel(l, i + 1, j + 1), tx);
    return lerp(bottom, top, ty);
}

double trilinear_lambda(const MipMap& mip, const Footprint& fp) {
    const Vec2 s = texel_scale(mip, 0);
    const double q = std::max(length({fp.r1.x * s.x, fp.r1.y * s.y}), length({fp.r2.x * s.x, fp.r2.y * s.y}));
    // Magnified (q < 1) and zero-size footprints use level 0.
    if (!(q > 1)) return 0.0;
    return std::min(std::log2(q), static_cast<double>(mip.levels() - 1));
}

Color4 trilinear_at(const MipMap& mip, double lambda, Vec2 uv, int32_t& texels) {
    const int l = static_cast<int>(std::floor(lambda));
    const float f = static_cast<float>(lambda - l);
    const Color4 fine = bilinear_at(mip, l, uv, texels);
    if (f == 0.f || l + 1 >= mip.levels()) return fine;
    return lerp(fine, bilinear_at(mip, l + 1, uv, texels), f);
}

Sample sample_nearest(const MipMap& mip, const Footprint& fp) {
    const Vec2 s = texel_scale(mip, 0);
    // floor puts a centre on a texel boundary in the texel to its right and top.
    Sample r;
    r.color = mip.texel(0, static_cast<int>(std::floor(fp.center.x * s.x)),
                        static_cast<int>(std::floor(fp.center.y * s.y)));
    r.texels = 1;
    r.path = Path::Nearest;
    return r;
}

Sample sample_bilinear(const MipMap& mip, const Footprint& fp) {
    Sample r;
    r.color = bilinear_at(mip, 0, fp.center, r.texels);
    r.path = Path::Bilinear;
    return r;
}

Sample sample_trilinear(const MipMap& mip, const Footprint& fp) {
    Sample r;
    const double lambda = trilinear_lambda(mip, fp);
    r.color = trilinear_at(mip, lambda, fp.center, r.texels);
    r.level = static_cast<float>(lambda);
    r.path = Path::Trilinear;
    return r;
}

}  // namespace ffmip
