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
#include <cstring>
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
    // The masked AVX-512 form: GCC 12 warns of the unmasked one's undefined
    // source.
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

// exp(-alpha r^2) - exp(-alpha) at r^2 = k / kLutSize: zero at the ellipse's
// rim, positive inside (the last entry is exp(-alpha 127/128) - exp(-alpha)).
// Rounded to float, held in double (exact), so a weight takes no conversion.
const std::array<double, kLutSize>& gaussian_lut() {
    static const std::array<double, kLutSize> lut = [] {
        std::array<double, kLutSize> t{};
        for (int k = 0; k < kLutSize; ++k)
            t[k] = static_cast<float>(std::exp(-kAlpha * k / kLutSize) - std::exp(-kAlpha));
        return t;
    }();
    return lut;
}

// A colour's four channels, in double.
using Channels = simd::Vec<double, 4>;

// LUT indices a tile holds per lane (ewa_level): kTileColumns columns of N
// rows, or kTileColumns lane groups of one row's columns.
constexpr int kTileColumns = 32;

// The largest lane of v.
template <int N>
FFMIP_LANES_INLINE double lane_max(const simd::Vec<double, N>& v) {
    if constexpr (N == 1) {
        return v[0];
    } else {
        simd::Vec<double, N / 2> lo, hi;
        std::memcpy(&lo, &v, sizeof lo);
        std::memcpy(&hi, reinterpret_cast<const char*>(&v) + sizeof lo, sizeof hi);
        return lane_max<N / 2>(simd::max<N / 2>(lo, hi));
    }
}

// The Gaussian-weighted mean of level l over ellipse k of e, in double; adds
// the texels it weighs to texels.
//
// N rows at a time (N = kDoubleLanes): their chords in the row lanes, then
// r^2 and the LUT index of each texel within the chords, a tile of them, in
// the row lanes column by column (rows of more than kTileColumns texels: a
// row at a time, in column lanes); then the tile's texels weighed one by one
// in texel order (rows, then columns), so the sums are the scalar loop's.
template <int M>
Channels ewa_level(const MipMap& mip, int l, const EwaEllipses<M>& e, int k, int64_t& texels) {
    const Level& lv = mip.level(l);
    const double cx = e.cx[k], cy = e.cy[k], A = e.A[k], B = e.B[k], C = e.C[k], R = e.R[k], S = e.S[k], F = e.F[k];
    const auto& lut = gaussian_lut();
    constexpr int N = simd::kDoubleLanes;
    using V = simd::Vec<double, N>;
    using I = simd::Vec<int32_t, N>;
    double lanes[N];
    for (int m = 0; m < N; ++m) lanes[m] = m;
    const V lane = simd::load<N>(lanes);
    Channels sum = {0, 0, 0, 0};
    double weight = 0;
    int64_t weighed = 0;  // texels, counted here and not through the reference
    auto weigh = [&](double w, const Color4& t) {
        weight += w;
        sum += w * widen(t);
    };
    // index[j N + m]: the LUT index of the texel in lane m of step j, -1
    // where it lies outside the ellipse or past its row's last column.
    int32_t index[kTileColumns * N];
    // Steps j < n of texels in lanes, the columns col + j step of the rows
    // at tt (ctt = C tt tt) up to the columns last: r^2 per lane as the
    // scalar ((A ss) ss + (B ss) tt) + (C tt) tt, and its LUT index: r^2
    // kLutSize truncated. Inside, r2 kLutSize < kLutSize, and r2 > -1 /
    // kLutSize (a positive form, rounded: kChordMargin's comment), so
    // truncation alone gives what clamping to [0, kLutSize - 1] first would.
    auto fill = [&](V col, double step, const V& last, const V& tt, const V& ctt, int n) FFMIP_LANES_INLINE_ATTR {
        for (int j = 0; j < n; ++j, col += step) {
            const V ss = col - cx;
            const V r2 = (A * ss * ss + B * ss * tt) + ctt;
            const simd::Mask<N> inside = (r2 < 1.0) & (col <= last);
            const V q = simd::select<N>(inside, r2 * double(kLutSize), simd::splat<N>(-1.0));
            simd::store<N>(index + j * N, __builtin_convertvector(q, I));
        }
    };
    // take(j, w) for the texels j < n in column order whose LUT indices q[j
    // stride] lie inside the ellipse, w their weights; counts them.
    auto each_inside = [&](const int32_t* q, int n, int stride, auto&& take) FFMIP_LANES_INLINE_ATTR {
        for (int j = 0; j < n; ++j) {
            if (q[j * stride] < 0) continue;
            ++weighed;
            take(j, lut[q[j * stride]]);
        }
    };
    // Weighs those of the texels p[0..n).
    auto weigh_texels = [&](const Color4* p, const int32_t* q, int n, int stride) FFMIP_LANES_INLINE_ATTR {
        each_inside(q, n, stride, [&](int j, double w) FFMIP_LANES_INLINE_ATTR { weigh(w, p[j]); });
    };
    // The same for black texels (zero).
    auto weigh_black = [&](const int32_t* q, int n, int stride) FFMIP_LANES_INLINE_ATTR {
        each_inside(q, n, stride, [&](int, double w) FFMIP_LANES_INLINE_ATTR { weight += w; });
    };
    // The same for the n texels from column s0 of row (row_in: inside the
    // level, else black), the columns through the wrap.
    auto weigh_wrapped = [&](int row, bool row_in, int s0, const int32_t* q, int n, int stride) FFMIP_LANES_INLINE_ATTR {
        each_inside(q, n, stride, [&](int j, double w) FFMIP_LANES_INLINE_ATTR {
            int c = s0 + j;
            if (row_in && wrap_index(c, lv.width, mip.wrap_u())) {
                weigh(w, lv.at(c, row));
            } else {
                weight += w;  // black: zero
            }
        });
    };
    const Color4* texels0 = lv.texels.data();
    const double width = lv.width;
    // The rows' chords N rows at a time, each lane's arithmetic the scalar.
    const int t1 = e.t1[k];
    for (int r0 = e.t0[k]; r0 <= t1; r0 += N) {
        const V rows = static_cast<double>(r0) + lane;
        const V tts = rows - cy;
        // The row's texels [s0, s1]: those within the chord where r^2 < 1 + kChordMargin, a
        // superset of those where the rounded r^2 < 1 (kChordMargin's comment).
        const V mids = R * tts / S,
                halfs = lane_sqrt<N>(F * simd::max<N>(simd::splat<N>(0.0), (1 + kChordMargin) * S - tts * tts)) / S;
        const V lo = cx + mids - halfs, hi = cx + mids + halfs;
        const V first = -simd::floor<N>(-lo);  // ceil(lo)
        // floor(hi); none past the ellipse's last row.
        const V last = simd::select<N>(rows <= static_cast<double>(t1), simd::floor<N>(hi), first - 1.0);
        const V ctts = C * tts * tts;
        const V count = last - first + 1.0;
        const unsigned some = lane_bits<N>(count > 0.0);  // the rows with texels
        // The rows whose texels [s0, s1] all lie inside the level (no wrap),
        // those whose columns do, and the inside rows' first texels' offsets
        // (whole numbers below the level's size: exact).
        const simd::Mask<N> columns_in = (first >= 0.0) & (last < width);
        const unsigned whole = lane_bits<N>((rows >= 0.0) & (rows < static_cast<double>(lv.height)) & columns_in);
        const unsigned wrap_v_only = lane_bits<N>(columns_in) & ~whole;
        const V offsets = rows * width + first;
        const I s0s = __builtin_convertvector(first, I), ns = __builtin_convertvector(count, I);
        // Row m's texels j, in lane m of step j, or (a row longer than a tile
        // holds) a row at a time in steps of N columns.
        auto weigh_row = [&](int m, int j0, int n, int stride, const int32_t* q) FFMIP_LANES_INLINE_ATTR {
            if (whole >> m & 1) return weigh_texels(texels0 + static_cast<int64_t>(offsets[m]) + j0, q, n, stride);
            int row = r0 + m;
            const bool row_in = wrap_index(row, lv.height, mip.wrap_v());
            if (wrap_v_only >> m & 1) {
                if (row_in) return weigh_texels(&lv.at(s0s[m] + j0, row), q, n, stride);
                return weigh_black(q, n, stride);
            }
            weigh_wrapped(row, row_in, s0s[m] + j0, q, n, stride);
        };
        if (lane_max<N>(count) <= kTileColumns) {
            fill(first, 1.0, last, tts, ctts, static_cast<int>(lane_max<N>(count)));
            for (unsigned b = some; b; b &= b - 1) {
                const int m = __builtin_ctz(b);
                weigh_row(m, 0, ns[m], N, index + m);
            }
            continue;
        }
        for (unsigned b = some; b; b &= b - 1) {
            const int m = __builtin_ctz(b);
            const V row_last = simd::splat<N>(last[m]), tt = simd::splat<N>(tts[m]), ctt = simd::splat<N>(ctts[m]);
            for (int j0 = 0; j0 < ns[m]; j0 += kTileColumns * N) {
                const int n = std::min(kTileColumns * N, ns[m] - j0);
                fill(first[m] + j0 + lane, static_cast<double>(N), row_last, tt, ctt, (n + N - 1) / N);
                weigh_row(m, j0, n, 1, index);
            }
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
