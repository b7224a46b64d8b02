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
// Each level then weighs fewer than 78 max_anisotropy texels (ewa_level's
// comment derives it), a pixel fewer than 155 max_anisotropy; the loop
// visits at most two texels a row beyond those.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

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

// The Gaussian-weighted mean of level l over the ellipse of d0, d1 (UV) at uv,
// in double; adds the texels it weighs to texels.
//
// In the level's texels, with a = d0, b = d1 there, the ellipse is
// {x : x^T M^-1 x < 1}, M = a a^T + b b^T + I (the identity keeps it a texel
// wide). After the shrink |a|, |b| <= 4 m and min(|a|, |b|) <= 4, m the
// anisotropy cap, so: its area pi sqrt(det M) <= pi sqrt((1 + |a|^2)(1 + |b|^2))
// <= 17 pi m; its half-extents sqrt(M_xx), sqrt(M_yy) <= sqrt(|a|^2 + |b|^2 + 1)
// <= sqrt(33) m. A row holds at most its chord + 1 texels, the chords sum to
// at most the area plus the longest, and there are at most 2 sqrt(M_yy) + 1
// rows: at most 17 pi m + 4 sqrt(33) m + 1 < 78 m texels (m >= 1).
std::array<double, 4> ewa_level(const MipMap& mip, int l, Vec2 uv, Vec2 d0, Vec2 d1, double max_anisotropy,
                                int64_t& texels) {
    const Level& lv = mip.level(l);
    const Vec2 s = texel_scale(mip, l);
    const double cx = uv.x * s.x - 0.5, cy = uv.y * s.y - 0.5;
    Vec2 a{d0.x * s.x, d0.y * s.y}, b{d1.x * s.x, d1.y * s.y};
    const double la = length(a), lb = length(b);
    const double shrink =
        std::min({1.0, kMaxShortAxis / std::min(la, lb), kMaxShortAxis * max_anisotropy / std::max(la, lb)});
    a = a * shrink, b = b * shrink;
    // M's entries, and det M as a sum of squares (no cancellation, >= 1).
    const double P = a.x * a.x + b.x * b.x + 1, S = a.y * a.y + b.y * b.y + 1, R = a.x * a.y + b.x * b.y;
    const double F = 1 + dot(a, a) + dot(b, b) + cross(a, b) * cross(a, b);
    // r^2 = x^T M^-1 x = (S ss^2 - 2 R ss tt + P tt^2) / F.
    const double A = S / F, B = -2 * R / F, C = P / F;
    const double v_half = std::sqrt(S);

    const auto& lut = gaussian_lut();
    constexpr int N = simd::kDoubleLanes;
    constexpr unsigned kAllLanes = (1u << N) - 1;
    using V = simd::Vec<double, N>;
    double offsets[N];
    for (int m = 0; m < N; ++m) offsets[m] = m;
    const V lane = simd::load<N>(offsets);
    using Channels = simd::Vec<double, 4>;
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
    const int t0 = static_cast<int>(std::ceil(cy - v_half)), t1 = static_cast<int>(std::floor(cy + v_half));
    for (int r0 = t0; r0 <= t1; r0 += N) {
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
    const Channels mean = sum / weight;
    return {mean[0], mean[1], mean[2], mean[3]};
}

}  // namespace

Sample sample_ewa(const MipMap& mip, const Footprint& fp, double max_anisotropy) {
    const Vec2 s0 = texel_scale(mip, 0);
    Vec2 major = fp.r1(), minor = fp.r2();
    auto len0 = [&](Vec2 d) { return length({d.x * s0.x, d.y * s0.y}); };
    double major_len = len0(major), minor_len = len0(minor);
    if (major_len < minor_len) std::swap(major, minor), std::swap(major_len, minor_len);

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
    Vec2 center = fp.center();
    Sample r;
    r.path = FilterPath::EWA;
    if (!(minor_len > 0)) {  // a point
        r.color = bilinear_at(mip, 0, center, r.texels);
        r.path = FilterPath::Bilinear;
        return r;
    }
    // A footprint many periods wide has its centre periods away from the
    // corners make_footprints shifted: whole periods off it (the same texels
    // through the wrap), so the ellipse's texels mostly lie inside the level.
    center = period_reduced(mip, center);
    // log2 is negative below 1 (and +0 at 1): no call where the clamp gives +0.
    const double lambda =
        minor_len <= 1 ? 0.0 : std::clamp(std::log2(minor_len), 0.0, static_cast<double>(mip.levels() - 1));
    const int l = static_cast<int>(std::floor(lambda));
    const double f = static_cast<float>(lambda - l);
    r.level = static_cast<float>(lambda);
    int64_t texels = 0;
    const std::array<double, 4> fine = ewa_level(mip, l, center, major, minor, max_anisotropy, texels);
    std::array<double, 4> color = fine;
    if (f != 0 && l + 1 < mip.levels()) {
        const std::array<double, 4> coarse = ewa_level(mip, l + 1, center, major, minor, max_anisotropy, texels);
        for (int c = 0; c < 4; ++c) color[c] = fine[c] + (coarse[c] - fine[c]) * f;
    }
    // In double until here, so the float colour lies within the weighed
    // texels' range (rounding to float is monotone, and their bounds are floats).
    for (int c = 0; c < 4; ++c) r.color.v[c] = static_cast<float>(color[c]);
    r.texels = static_cast<int32_t>(std::min<int64_t>(texels, std::numeric_limits<int32_t>::max()));
    return r;
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
