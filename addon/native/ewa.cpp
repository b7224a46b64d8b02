// Elliptical weighted average (Greene & Heckbert 1986) with Gaussian weights,
// after pbrt-v4's MIPMap::EWA: the ellipse spanned by the derivative vectors,
// its anisotropy capped, filtered in the two levels around its minor axis.
//
// Bounded work. pbrt's level choice leaves the shorter axis 1 to 2 texels
// long at the finer level of a square power-of-two pyramid (up to 4 on odd
// sizes), and the longer at most max_anisotropy times that. Where a level
// still holds more (its top, reached by a footprint larger than the texture;
// an axis already one texel wide) the ellipse is shrunk about its centre, in
// the level's texels, until the shorter vector is at most kMaxShortAxis
// texels long and the longer at most max_anisotropy times kMaxShortAxis.
// Each level then weighs fewer than 78 max_anisotropy texels (ellipse_lanes'
// comment derives it), a pixel fewer than 155 max_anisotropy; the loop
// visits at most two texels a row beyond those.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "ewa.h"
#include "sampling.h"
#include "simd.h"

#include "isa_begin.h"

#include "simd_isa.h"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace ffmip::FFMIP_ISA_NS {

namespace {

constexpr int kLutSize = 128;
constexpr double kAlpha = 2.0;  // Gaussian falloff, as pbrt
// The longest the shorter derivative vector may be at the level it is
// filtered in, in that level's texels: twice pbrt's 2, which an odd size (up to
// twice as many texels a level as a power of two's) reaches without a shrink.
constexpr double kMaxShortAxis = 4.0;
// A row visits the texels within its chord of the ellipse r^2 < 1 + kChordMargin
// (ewa_level). That is every texel whose rounded r^2 is below 1: the rounding
// of r^2 is at most a few ulps of its terms' magnitude, which M's condition
// (at most 33 m^2 + 1 after the shrink, m the anisotropy cap) bounds by
// about 1e-8 even at m = 1024, and the chord's own rounding is smaller
// still. It is also within the whole texels around the exact chord that the
// rows visited before, so the texels weighed, and the bits, are the same.
constexpr double kChordMargin = 1e-6;

// The lanes of m that are set, as bits (lane i at bit i).
template <int N>
FFMIP_LANES_INLINE unsigned lane_bits(const simd::Mask<N>& m) {
#if defined(FFMIP_ISA_AVX512)
    if constexpr (N == 8) return _mm512_movepi64_mask(reinterpret_cast<__m512i>(m));
#endif
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
    if constexpr (N == 4) return static_cast<unsigned>(_mm256_movemask_pd(reinterpret_cast<__m256d>(m)));
#endif
#if defined(__SSE2__)
    if constexpr (N == 2) return static_cast<unsigned>(_mm_movemask_pd(reinterpret_cast<__m128d>(m)));
#endif
    unsigned bits = 0;
    for (int i = 0; i < N; ++i) bits |= static_cast<unsigned>(m[i] & 1) << i;
    return bits;
}

// std::sqrt per lane (correctly rounded, as the scalar).
template <int N>
FFMIP_LANES_INLINE simd::Vec<double, N> lane_sqrt(const simd::Vec<double, N>& v) {
#if defined(FFMIP_ISA_AVX512)
    // The masked AVX-512 forms (here and in lut_weights): GCC 12 warns of the
    // unmasked ones' undefined source.
    if constexpr (N == 8) {
        const __m512d x = reinterpret_cast<__m512d>(v);
        return reinterpret_cast<simd::Vec<double, N>>(_mm512_mask_sqrt_pd(x, 0xff, x));
    }
#endif
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
    if constexpr (N == 4) return reinterpret_cast<simd::Vec<double, N>>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(v)));
#endif
#if defined(__SSE2__)
    if constexpr (N == 2) return reinterpret_cast<simd::Vec<double, N>>(_mm_sqrt_pd(reinterpret_cast<__m128d>(v)));
#endif
    simd::Vec<double, N> r;
    for (int i = 0; i < N; ++i) r[i] = std::sqrt(v[i]);
    return r;
}

// lut[k] per lane, widened to double (exact); every k in [0, kLutSize).
template <int N>
FFMIP_LANES_INLINE simd::Vec<double, N> lut_weights(const float* lut, const simd::Vec<int32_t, N>& k) {
#if defined(FFMIP_ISA_AVX512)
    if constexpr (N == 8)
        return reinterpret_cast<simd::Vec<double, N>>(_mm512_mask_cvtps_pd(
            _mm512_setzero_pd(), 0xff, _mm256_i32gather_ps(lut, reinterpret_cast<__m256i>(k), 4)));
#endif
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
    if constexpr (N == 4)
        return reinterpret_cast<simd::Vec<double, N>>(
            _mm256_cvtps_pd(_mm_i32gather_ps(lut, reinterpret_cast<__m128i>(k), 4)));
#endif
    simd::Vec<double, N> w;
    for (int i = 0; i < N; ++i) w[i] = lut[k[i]];
    return w;
}

// exp(-alpha r^2) - exp(-alpha) at r^2 = k / kLutSize: zero at the ellipse's
// rim, positive inside (the last entry is exp(-alpha 127/128) - exp(-alpha)).
const std::array<float, kLutSize>& gaussian_lut() {
    static const std::array<float, kLutSize> lut = [] {
        std::array<float, kLutSize> t{};
        for (int k = 0; k < kLutSize; ++k)
            t[k] = static_cast<float>(std::exp(-kAlpha * k / kLutSize) - std::exp(-kAlpha));
        return t;
    }();
    return lut;
}

// A colour's four channels, in double.
using Channels = simd::Vec<double, 4>;

// The Gaussian-weighted mean of level l over ellipse k of e, in double; adds
// the texels it weighs to texels.
template <int M>
Channels ewa_level(const MipMap& mip, int l, const EwaEllipses<M>& e, int k, int64_t& texels) {
    const Level& lv = mip.level(l);
    const double cx = e.cx[k], cy = e.cy[k], A = e.A[k], B = e.B[k], C = e.C[k], R = e.R[k], S = e.S[k], F = e.F[k];
    const auto& lut = gaussian_lut();
    constexpr int N = simd::kDoubleLanes;
    constexpr unsigned kAllLanes = (1u << N) - 1;
    using V = simd::Vec<double, N>;
    double offsets[N];
    for (int m = 0; m < N; ++m) offsets[m] = m;
    const V lane = simd::load<N>(offsets);
    Channels sum = {0, 0, 0, 0};
    double weight = 0;
    int64_t weighed = 0;  // texels, counted here and not through the reference
    auto weigh = [&](double w, const Color4& t) {
        weight += w;
        sum += w * widen(t);
    };
    // A lane group of texels, the columns col of the rows at tt (ctt = C tt
    // tt; one row's as scalars, two rows' as lanes) up to the columns row_last: r^2 in lanes, each lane's arithmetic
    // the scalar ((A ss) ss + (B ss) tt) + (C tt) tt, and where any lanes lie
    // inside the ellipse, take(in, w) with those lanes' bits (counted into
    // weighed) and their LUT weights.
    auto group = [&](const V& col, const V& row_last, const auto& tt, const auto& ctt, auto&& take) FFMIP_LANES_INLINE_ATTR {
        const V ss = col - cx;
        const V r2 = (A * ss * ss + B * ss * tt) + ctt;
        const simd::Mask<N> inside = (r2 < 1.0) & (col <= row_last);
        const unsigned in = lane_bits<N>(inside);
        if (!in) return;
        weighed += __builtin_popcount(in);
        // The LUT index: r2 kLutSize truncated, 0 in the lanes outside (r2
        // may be any value there). Inside, r2 kLutSize < kLutSize, and r2 >
        // -1 / kLutSize (a positive form, rounded: kChordMargin's comment),
        // so truncation alone gives what clamping to [0, kLutSize - 1] first
        // would.
        const V k = simd::select<N>(inside, r2 * double(kLutSize), simd::splat<N>(0.0));
        take(in, lut_weights<N>(lut.data(), __builtin_convertvector(k, simd::Vec<int32_t, N>)));
    };
    // Weighs the texels p[j] of the lanes j in the bits in (some of the
    // lanes in the constant full), their weights w.
    auto weigh_lanes = [&](const Color4* p, unsigned in, const V& w, unsigned full) FFMIP_LANES_INLINE_ATTR {
        if (in == full) {
            for (int j = 0; j < N; ++j)
                if (full >> j & 1) weigh(w[j], p[j]);
            return;
        }
        for (; in; in &= in - 1) {
            const int j = __builtin_ctz(in);
            weigh(w[j], p[j]);
        }
    };
    // Two rows inside the level, each at most H texels long, share a lane
    // group: the first's columns in lanes [0, H), the next's in [H, N). Not
    // with two lanes, where a pair of one-texel rows costs more than it saves.
    constexpr bool kPairRows = N >= 4;
    constexpr int H = N / 2;
    constexpr unsigned kLowLanes = (1u << H) - 1;
    const simd::Mask<N> low = lane < static_cast<double>(H);
    const V half_lane = simd::select<N>(low, lane, lane - static_cast<double>(H));
    // The rows' chords N rows at a time, each lane's arithmetic the scalar.
    const int t1 = e.t1[k];
    for (int r0 = e.t0[k]; r0 <= t1; r0 += N) {
        const V tts = (static_cast<double>(r0) + lane) - cy;
        // The row's texels [s0, s1]: those within the chord where r^2 < 1 + kChordMargin, a
        // superset of those where the rounded r^2 < 1 (kChordMargin's comment).
        const V mids = R * tts / S,
                halfs = lane_sqrt<N>(F * simd::max<N>(simd::splat<N>(0.0), (1 + kChordMargin) * S - tts * tts)) / S;
        const V lo = cx + mids - halfs, hi = cx + mids + halfs;
        const V first = -simd::floor<N>(-lo), last = simd::floor<N>(hi);  // ceil(lo), floor(hi)
        const V ctts = C * tts * tts;
        // The rows whose texels [s0, s1] all lie inside the level: no wrap.
        const V rows = static_cast<double>(r0) + lane;
        const unsigned whole = lane_bits<N>((rows >= 0.0) & (rows < static_cast<double>(lv.height)) &
                                            (first >= 0.0) & (last < static_cast<double>(lv.width)));
        int32_t s0s[N], s1s[N];
        simd::store<N>(s0s, __builtin_convertvector(first, simd::Vec<int32_t, N>));
        simd::store<N>(s1s, __builtin_convertvector(last, simd::Vec<int32_t, N>));
        for (int m = 0; m < N && r0 + m <= t1; ++m) {
            const int it = r0 + m, s0 = s0s[m], s1 = s1s[m];
            if (s0 > s1) continue;
            const double tt = tts[m], ctt = ctts[m];
            // take(in, w, is0) weighs the texels is0 + j of the lanes j in the
            // bits in, their weights w, in column order.
            auto groups = [&](auto&& take) FFMIP_LANES_INLINE_ATTR {
                const V row_last = simd::splat<N>(last[m]);
                V col = first[m] + lane;  // whole numbers: exact
                for (int is0 = s0; is0 <= s1; is0 += N, col += static_cast<double>(N)) {
                    group(col, row_last, tt, ctt,
                          [&](unsigned in, const V& w) FFMIP_LANES_INLINE_ATTR { take(in, w, is0); });
                }
            };
            if (whole >> m & 1) {
                const Color4* texel = &lv.at(0, it);
                const int n = m + 1;
                if (kPairRows && s1 - s0 < H && n < N && r0 + n <= t1 && (whole >> n & 1) && s1s[n] - s0s[n] < H) {
                    const V col = simd::select<N>(low, simd::splat<N>(first[m]), simd::splat<N>(first[n])) + half_lane;
                    const V row_last = simd::select<N>(low, simd::splat<N>(last[m]), simd::splat<N>(last[n]));
                    const V tt2 = simd::select<N>(low, simd::splat<N>(tt), simd::splat<N>(tts[n]));
                    const V ctt2 = simd::select<N>(low, simd::splat<N>(ctt), simd::splat<N>(ctts[n]));
                    group(col, row_last, tt2, ctt2, [&](unsigned in, const V& w) FFMIP_LANES_INLINE_ATTR {
                        weigh_lanes(texel + s0, in & kLowLanes, w, kLowLanes);
                        // Lane H + j holds column s0s[n] + j of row it + 1.
                        weigh_lanes(&lv.at(0, it + 1) + s0s[n] - H, in & ~kLowLanes, w, kAllLanes & ~kLowLanes);
                    });
                    ++m;
                    continue;
                }
                groups([&](unsigned in, const V& w, int is0)
                           FFMIP_LANES_INLINE_ATTR { weigh_lanes(texel + is0, in, w, kAllLanes); });
                continue;
            }
            int row = it;
            const bool row_in = wrap_index(row, lv.height, mip.wrap_v());
            groups([&](unsigned in, const V& w, int is0) FFMIP_LANES_INLINE_ATTR {
                for (; in; in &= in - 1) {
                    const int j = __builtin_ctz(in);
                    int c = is0 + j;
                    if (row_in && wrap_index(c, lv.width, mip.wrap_u())) {
                        weigh(w[j], lv.at(c, row));
                    } else {
                        weight += w[j];  // black: zero
                    }
                }
            });
        }
    }
    // The unit disc lies inside the ellipse (M >= I), and a disc of radius 1
    // holds a texel centre, whose weight is positive.
    FFMIP_DCHECK(weight > 0);
    texels += weighed;
    return sum / weight;
}

// Ellipses in lanes, the same bits in each as the scalar set-up: level k of
// L pixels, with level sizes (w, h) in texels, the centres u (in UV) and the
// axes major, minor (in UV, the anisotropy capped), into ellipses g..g + L.
//
// In the level's texels, with a = major, b = minor there, the ellipse is
// {x : x^T M^-1 x < 1}, M = a a^T + b b^T + I (the identity keeps it a texel
// wide). After the shrink |a|, |b| <= 4 m and min(|a|, |b|) <= 4, m the
// anisotropy cap, so: its area pi sqrt(det M) <= pi sqrt((1 + |a|^2)(1 + |b|^2))
// <= 17 pi m; its half-extents sqrt(M_xx), sqrt(M_yy) <= sqrt(|a|^2 + |b|^2 + 1)
// <= sqrt(33) m. A row holds at most its chord + 1 texels, the chords sum to
// at most the area plus the longest, and there are at most 2 sqrt(M_yy) + 1
// rows: at most 17 pi m + 4 sqrt(33) m + 1 < 78 m texels (m >= 1).
template <int L, int N>
FFMIP_LANES_INLINE void ellipse_lanes(const simd::Vec<double, L>& w, const simd::Vec<double, L>& h,
                                      const Vec2Lanes<L>& u, const Vec2Lanes<L>& major, const Vec2Lanes<L>& minor,
                                      double max_anisotropy, EwaEllipses<N>& e, int g) {
    using D = simd::Vec<double, L>;
    D ax = major.x * w, ay = major.y * h, bx = minor.x * w, by = minor.y * h;
    const D la = lane_sqrt<L>(ax * ax + ay * ay), lb = lane_sqrt<L>(bx * bx + by * by);
    // std::min({1, ..., ...}): the first of the smallest.
    const D shrink = simd::min<L>(simd::min<L>(simd::splat<L>(1.0), kMaxShortAxis / simd::min<L>(la, lb)),
                                  kMaxShortAxis * max_anisotropy / simd::max<L>(la, lb));
    ax = ax * shrink, ay = ay * shrink, bx = bx * shrink, by = by * shrink;
    // M's entries, and det M as a sum of squares (no cancellation, >= 1).
    const D P = ax * ax + bx * bx + 1, S = ay * ay + by * by + 1, R = ax * ay + bx * by;
    const D cross = ax * by - ay * bx;
    const D F = 1 + (ax * ax + ay * ay) + (bx * bx + by * by) + cross * cross;
    // r^2 = x^T M^-1 x = (S ss^2 - 2 R ss tt + P tt^2) / F.
    const D cx = u.x * w - 0.5, cy = u.y * h - 0.5, v_half = lane_sqrt<L>(S);
    simd::store<L>(e.cx + g, cx);
    simd::store<L>(e.cy + g, cy);
    simd::store<L>(e.A + g, S / F);
    simd::store<L>(e.B + g, -2 * R / F);
    simd::store<L>(e.C + g, P / F);
    simd::store<L>(e.R + g, R);
    simd::store<L>(e.S + g, S);
    simd::store<L>(e.F + g, F);
    simd::store<L>(e.t0 + g, __builtin_convertvector(-simd::floor<L>(v_half - cy), simd::Vec<int32_t, L>));  // ceil
    simd::store<L>(e.t1 + g, __builtin_convertvector(simd::floor<L>(cy + v_half), simd::Vec<int32_t, L>));
}

}  // namespace

template <int N>
void EwaPlans<N>::plan(const Ewa& f, const Footprint* fp) {
    constexpr int L = simd::kDoubleLanes;
    static_assert(N % L == 0, "a block is whole lane groups");
    using D = simd::Vec<double, L>;
    using I = simd::Vec<int32_t, L>;
    const MipMap& mip = f.mip;
    const Vec2 s0 = texel_scale(mip, 0);
    const double top = mip.levels() - 1;
    const I top_level = simd::splat<L>(mip.levels() - 1);
    // Length in level-0 texels of a vector in UV.
    auto len0 = [&](const D& x, const D& y) FFMIP_LANES_INLINE_ATTR {
        const D sx = x * s0.x, sy = y * s0.y;
        return lane_sqrt<L>(sx * sx + sy * sy);
    };
    for (int g = 0; g < N; g += L) {
        const QuadLanes<L> q = load_quads<L>(&fp[g].uv.p[0].x, L);
        // Footprint::r1() and r2(), the longer the major axis.
        const Vec2Lanes<L> r1{((q.x[1] - q.x[0]) + (q.x[2] - q.x[3])) * 0.5, ((q.y[1] - q.y[0]) + (q.y[2] - q.y[3])) * 0.5};
        const Vec2Lanes<L> r2{((q.x[3] - q.x[0]) + (q.x[2] - q.x[1])) * 0.5, ((q.y[3] - q.y[0]) + (q.y[2] - q.y[1])) * 0.5};
        const D len1 = len0(r1.x, r1.y), len2 = len0(r2.x, r2.y);
        const simd::Mask<L> swap = len1 < len2;
        const Vec2Lanes<L> major{swap ? r2.x : r1.x, swap ? r2.y : r1.y};
        Vec2Lanes<L> minor{swap ? r1.x : r2.x, swap ? r1.y : r2.y};
        const D major_len = swap ? len2 : len1;
        D minor_len = swap ? len1 : len2;

        // Cap the anisotropy by widening the minor axis, as pbrt does.
        const simd::Mask<L> capped = (minor_len > 0) & (minor_len * f.max_anisotropy < major_len);
        const D grow = major_len / (minor_len * f.max_anisotropy);
        minor = {capped ? minor.x * grow : minor.x, capped ? minor.y * grow : minor.y};
        minor_len = capped ? minor_len * grow : minor_len;
        // A needle: give it the narrowest width the anisotropy cap allows.
        const simd::Mask<L> needle = ~(minor_len > 0) & (major_len > 0);
        const double narrow = 1.0 / f.max_anisotropy;
        const Vec2Lanes<L> across{-major.y * narrow, major.x * narrow};
        minor = {needle ? across.x : minor.x, needle ? across.y : minor.y};
        minor_len = needle ? len0(across.x, across.y) : minor_len;
        const simd::Mask<L> point = ~(minor_len > 0);

        const Vec2Lanes<L> c = centers<L>(q);
        simd::store<L>(center_x + g, c.x);
        simd::store<L>(center_y + g, c.y);
        // A footprint many periods wide has its centre periods away from the
        // corners make_footprints shifted: whole periods off it (the same
        // texels through the wrap), so the ellipse's texels mostly lie inside
        // the level.
        const Vec2Lanes<L> u{c.x - period_shift<L>(c.x, mip.wrap_u()), c.y - period_shift<L>(c.y, mip.wrap_v())};
        // log2 is negative below 1 (and +0 at 1): no call where the clamp gives +0.
        D lambdas = simd::splat<L>(0.0);
        for (int i = 0; i < L; ++i)
            if (!(minor_len[i] <= 1)) lambdas[i] = std::clamp(std::log2(minor_len[i]), 0.0, top);
        simd::store<L>(lambda + g, lambdas);
        const I l = __builtin_convertvector(lambdas, I);  // lambda >= 0: truncation is floor
        const I points = __builtin_convertvector(point, I);  // -1 where a point
        simd::store<L>(level + g, l | points);
        D w, h;
        level_sizes<L>(mip, l, w, h);
        ellipse_lanes<L>(w, h, u, major, minor, f.max_anisotropy, ellipse[0], g);
        // The next level only where some lane has a fraction (finish reads
        // it for no other).
        if (!simd::any<L>(lambdas != __builtin_convertvector(l, D))) continue;
        level_sizes<L>(mip, l < top_level ? l + 1 : top_level, w, h);
        ellipse_lanes<L>(w, h, u, major, minor, f.max_anisotropy, ellipse[1], g);
    }
}

template <int N>
Sample EwaPlans<N>::finish(const Ewa& f, int k) const {
    const MipMap& mip = f.mip;
    Sample r;
    const int l = level[k];
    if (l < 0) {  // a point
        r.color = bilinear_at(mip, 0, {center_x[k], center_y[k]}, r.texels);
        r.path = FilterPath::Bilinear;
        return r;
    }
    r.path = FilterPath::EWA;
    const double fraction = static_cast<float>(lambda[k] - l);
    r.level = static_cast<float>(lambda[k]);
    int64_t texels = 0;
    const Channels fine = ewa_level(mip, l, ellipse[0], k, texels);
    Channels color = fine;
    if (fraction != 0 && l + 1 < mip.levels()) {
        const Channels coarse = ewa_level(mip, l + 1, ellipse[1], k, texels);
        color = fine + (coarse - fine) * fraction;
    }
    // In double until here, so the float colour lies within the weighed
    // texels' range (rounding to float is monotone, and their bounds are floats).
    r.color = narrow(color);
    r.texels = static_cast<int32_t>(std::min<int64_t>(texels, std::numeric_limits<int32_t>::max()));
    return r;
}

// The block filter.cpp runs (footprint.h).
template struct EwaPlans<kBlock>;

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
