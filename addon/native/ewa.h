// Elliptical weighted average (ewa.cpp) on blocks of pixels (filter.cpp's
// run_blocks): the plan works out each pixel's ellipse in lanes (its axes
// with the anisotropy capped, its level, and the ellipse's quadratic form and
// rows in each of the two levels it blends), the texels are weighed per pixel
// in texel order.
#pragma once

#include <cstdint>

#include "isa.h"
#include "footprint.h"
#include "mipmap.h"
#include "sample.h"

namespace ffmip::FFMIP_ISA_NS {

// The filter a block's plans are given: the texture and the anisotropy cap
// (ewa_max_anisotropy, 1 to 1024: the longer axis at most this many times the
// shorter).
struct Ewa {
    const MipMap& mip;
    double max_anisotropy;
};

// The ellipses {x : x^T M^-1 x < 1} of N pixels in one level each, in that
// level's texels (ewa.cpp derives M), structure of arrays: the centre (cx,
// cy) in texel coordinates (texel centres on integers), r^2 = A ss^2 + B ss
// tt + C tt^2 at the offset (ss, tt) from it, M's entries R = M_xy and S =
// M_yy and F = det M for the rows' chords, and the rows t0..t1 it spans.
template <int N>
struct EwaEllipses {
    double cx[N], cy[N], A[N], B[N], C[N], R[N], S[N], F[N];
    int32_t t0[N], t1[N];
};

// EWA on a block of N pixels, structure of arrays: plan() works out the
// ellipses in lanes from footprints fp[0..N) as make_footprints leaves them
// (any finite ones in the lanes of invalid pixels), finish(k) weighs pixel
// k's texels. The same bits per pixel as the scalar set-up it replaced: the
// same terms, each lane's branches taken as selects. ewa.cpp defines the
// members, and instantiates them for filter.cpp's block of 8.
template <int N>
struct EwaPlans {
    int32_t level[N];           // floor(lambda); -1 for a point, filtered bilinear at the centre
    double lambda[N];           // the level blended, within the pyramid
    double center_x[N], center_y[N];  // in UV (a point's)
    // In levels floor(lambda) and the next (clamped to the pyramid; planned
    // for the lane groups where some pixel's lambda has a fraction, read
    // only where it has one and that level exists).
    EwaEllipses<N> ellipse[2];

    void plan(const Ewa& f, const Footprint* fp);
    void prefetch(const Ewa&, int) const {}
    Sample finish(const Ewa& f, int k) const;
};

}  // namespace ffmip::FFMIP_ISA_NS
