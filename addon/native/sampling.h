// Point, bilinear and trilinear sampling: the three basic modes, and the
// primitives that footprint assembly, EWA, FFM's fallbacks and the reference's
// degenerate cases build on. Inline, so every mode's batch loop compiles them
// into its own body.
#pragma once

#include <algorithm>
#include <cmath>

#include "isa.h"
#include "sample.h"
#include "log2.h"

namespace ffmip::FFMIP_ISA_NS {

// Texels per UV unit on each axis of level l: (width, height).
inline Vec2 texel_scale(const MipMap& mip, int l) {
    const Level& lv = mip.level(l);
    return {static_cast<double>(lv.width), static_cast<double>(lv.height)};
}

// The 2 x 2 texels bilinear interpolation reads at a UV point of a level: the
// lower-left one, (i0, j0), and the point's fractions tx, ty between them.
struct BilinearCell {
    int i0, j0;
    float tx, ty;
    // Whether all four lie inside the level (one unsigned compare per axis):
    // no wrap to apply.
    bool inside(const Level& lv) const {
        return static_cast<unsigned>(i0) < static_cast<unsigned>(lv.width - 1) &&
               static_cast<unsigned>(j0) < static_cast<unsigned>(lv.height - 1);
    }
};

inline BilinearCell bilinear_cell(const Level& lv, Vec2 uv) {
    // Texel centres sit at half-integers: shift so they land on integers.
    const double x = uv.x * lv.width - 0.5, y = uv.y * lv.height - 0.5;
    const double fx = std::floor(x), fy = std::floor(y);
    return {static_cast<int>(fx), static_cast<int>(fy), static_cast<float>(x - fx), static_cast<float>(y - fy)};
}

// Bilinear interpolation of level l at a UV point; adds its fetches to texels.
inline Color4 bilinear_at(const MipMap& mip, int l, Vec2 uv, int32_t& texels) {
    const Level& lv = mip.level(l);
    const BilinearCell cell = bilinear_cell(lv, uv);
    const int i0 = cell.i0, j0 = cell.j0;
    const float tx = cell.tx, ty = cell.ty;
    texels += 4;
    if (cell.inside(lv)) {
        const Color4* row0 = &lv.at(i0, j0);
        const Color4* row1 = row0 + lv.width;
        return lerp(lerp(row0[0], row0[1], tx), lerp(row1[0], row1[1], tx), ty);
    }
    // Wrap each axis once: two columns and two rows serve all four texels.
    int i1 = i0 + 1, j1 = j0 + 1, iw = i0, jw = j0;
    const bool in_i0 = wrap_index(iw, lv.width, mip.wrap_u()), in_i1 = wrap_index(i1, lv.width, mip.wrap_u());
    const bool in_j0 = wrap_index(jw, lv.height, mip.wrap_v()), in_j1 = wrap_index(j1, lv.height, mip.wrap_v());
    auto at = [&](bool in_i, int i, bool in_j, int j) { return in_i && in_j ? lv.at(i, j) : Color4{}; };
    const Color4 bottom = lerp(at(in_i0, iw, in_j0, jw), at(in_i1, i1, in_j0, jw), tx);
    const Color4 top = lerp(at(in_i0, iw, in_j1, j1), at(in_i1, i1, in_j1, j1), tx);
    return lerp(bottom, top, ty);
}

// Trilinear's level (eqs 4-5): log2 of the longer derivative in level-0
// texels, clamped to the pyramid; 0 for magnified and zero-size footprints.
inline double trilinear_lambda(const MipMap& mip, const Footprint& fp) {
    const Vec2 s = texel_scale(mip, 0);
    const Vec2 r1 = fp.r1(), r2 = fp.r2();
    const Vec2 a{r1.x * s.x, r1.y * s.y}, b{r2.x * s.x, r2.y * s.y};
    const double q2 = std::max(dot(a, a), dot(b, b));  // q^2: log2 q = log2(q^2) / 2, no square root
    if (!(q2 > 1)) return 0.0;
    return std::min(0.5 * log2_fast(q2), static_cast<double>(mip.levels() - 1));
}

// Trilinear: bilinear in floor(lambda) and the next level, lerp by the fraction.
inline Color4 trilinear_at(const MipMap& mip, double lambda, Vec2 uv, int32_t& texels) {
    const int l = static_cast<int>(lambda);  // lambda >= 0: truncation is floor
    const float f = static_cast<float>(lambda - l);
    const Color4 fine = bilinear_at(mip, l, uv, texels);
    if (f == 0.f || l + 1 >= mip.levels()) return fine;
    return lerp(fine, bilinear_at(mip, l + 1, uv, texels), f);
}

inline Sample sample_nearest(const MipMap& mip, const Footprint& fp) {
    const Vec2 s = texel_scale(mip, 0);
    // floor puts a centre on a texel boundary in the texel to its right and top.
    Sample r;
    const Vec2 c = fp.center();
    r.color = mip.texel(0, static_cast<int>(std::floor(c.x * s.x)), static_cast<int>(std::floor(c.y * s.y)));
    r.texels = 1;
    r.path = FilterPath::Nearest;
    return r;
}

inline Sample sample_bilinear(const MipMap& mip, const Footprint& fp) {
    Sample r;
    r.color = bilinear_at(mip, 0, fp.center(), r.texels);
    r.path = FilterPath::Bilinear;
    return r;
}

// Trilinear at level lambda (trilinear_lambda) and UV point uv.
inline Sample trilinear_sample(const MipMap& mip, double lambda, Vec2 uv) {
    Sample r;
    r.color = trilinear_at(mip, lambda, uv, r.texels);
    r.level = static_cast<float>(lambda);
    r.path = FilterPath::Trilinear;
    return r;
}

inline Sample sample_trilinear(const MipMap& mip, const Footprint& fp) {
    return trilinear_sample(mip, trilinear_lambda(mip, fp), fp.center());
}

// ---- Trilinear in two steps, for a batch that asks for texels ahead ----------

// Asks the memory system for the four texels bilinear_at reads at uv in level
// l, where they lie inside the level (the wrapped ones at an edge are left to
// the lookup).
inline void prefetch_bilinear(const MipMap& mip, int l, Vec2 uv) {
    const Level& lv = mip.level(l);
    const BilinearCell cell = bilinear_cell(lv, uv);
    if (cell.inside(lv)) {
        const Color4* row0 = &lv.at(cell.i0, cell.j0);
        // A pair of texels (32 bytes) straddles two cache lines one time in four.
        prefetch(row0), prefetch(row0 + 1), prefetch(row0 + lv.width), prefetch(row0 + lv.width + 1);
    }
}

// prepare_trilinear() plans a pixel (its TrilinearPending, sample.h) and asks
// for its texels at both levels; finish_trilinear() filters it, with the
// result of sample_trilinear().
inline void prepare_trilinear(const MipMap& mip, TrilinearPending& p) {
    p.lambda = trilinear_lambda(mip, p.fp);
    p.uv = p.fp.center();
    const int l = static_cast<int>(p.lambda);
    prefetch_bilinear(mip, l, p.uv);
    if (l + 1 < mip.levels()) prefetch_bilinear(mip, l + 1, p.uv);
}

inline Sample finish_trilinear(const MipMap& mip, const TrilinearPending& p) {
    return trilinear_sample(mip, p.lambda, p.uv);
}

}  // namespace ffmip::FFMIP_ISA_NS
