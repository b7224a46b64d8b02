// Exact references: the box mean of level 0 over the quad, and supersampling.
//
// The box mean integrates the piecewise-constant texture over the quad by
// Green's theorem: the integral of t over a region is the loop integral of
// F dv, F(x, y) = integral of t from 0 to x along the row through y. In a
// cell (i, j), F = R_j(i) + t_ij (x - i) with R_j(i) the row's running sum, so
// each piece of an edge contributes dy (R_j(i) + t_ij (mean x - i)) exactly.
// The cost follows the quad's perimeter in texels, not its area.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "coverage.h"
#include "parallel.h"
#include "sampling.h"
#include "simd.h"

#include "isa_begin.h"

#include "simd_isa.h"

namespace ffmip::FFMIP_ISA_NS {

Sample edge_mean(const MipMap& mip, int l, const Quad& q) {
    Sample r;
    r.level = static_cast<float>(l);
    r.path = FilterPath::Degenerate;
    // Anchor at the corners' mean and sums in double: relabelling the corners
    // reorders the edges, and this keeps the result the same to the last bit.
    const Vec2 m = corner_mean(q);
    const Color4 anchor = mip.texel(l, static_cast<int>(std::floor(m.x)), static_cast<int>(std::floor(m.y)));
    double sum[4] = {0, 0, 0, 0}, total = 0;
    for (int k = 0; k < 4; ++k)
        walk_segment(q.p[k], q.p[(k + 1) % 4], [&](int i, int j, Vec2 p, Vec2 e) {
            const double len = length(e - p);
            ++r.texels;
            if (!(len > 0)) return;
            const Color4 t = mip.texel(l, i, j);
            for (int c = 0; c < 4; ++c) sum[c] += len * (double(t.v[c]) - anchor.v[c]);
            total += len;
        });
    r.color = anchor;
    if (total > 0)
        for (int c = 0; c < 4; ++c) r.color.v[c] = static_cast<float>(anchor.v[c] + sum[c] / total);
    return r;
}

namespace {

// A texel's channels in double, one a lane; lanes C and up are not read back.
using Channels = simd::Vec<double, 4>;

// C doubles from p in lanes 0 .. C-1, zero in the rest.
template <int C>
FFMIP_LANES_INLINE Channels load_channels(const double* p) {
    Channels v = {0, 0, 0, 0};
    std::memcpy(&v, p, C * sizeof(double));
    return v;
}

// Running sums R_j(i) for columns i in [0, W] of a level-0 row j, as a
// RowPrefix kept at every column holds them. A sparse RowPrefix keeps one every
// stride() columns and the texels after it are added (RowPrefix::extend); the walk
// asks for neighbouring columns of a row in turn, so the cursor keeps the
// partial sums of the block of columns it last added up and extends them as
// far as asked, each addition made once per block visit.
template <int C>
class PrefixCursor {
  public:
    PrefixCursor(const RowPrefix& rp) : rp_(rp), stride_(rp.stride()) {}

    Channels operator()(int i, int j) {
        if (stride_ == 1) return load_channels<C>(rp_.at(i, j));
        if (i == rp_.width()) return load_channels<C>(rp_.total(j));
        const int m0 = rp_.kept_column(i);
        if (j != row_ || m0 != m0_) {
            row_ = j, m0_ = m0, filled_ = 0;
            part_[0] = load_channels<C>(rp_.kept(i, j));
        }
        if (filled_ < i - m0) {
            rp_.extend(m0, j, filled_, i - m0, part_, [](const Color4& t) { return widen(t); });
            filled_ = i - m0;
        }
        return part_[i - m0];
    }

  private:
    const RowPrefix& rp_;
    const int stride_;
    int row_ = -1, m0_ = 0, filled_ = 0;  // part_[0 .. filled_] = R_row(m0_ .. m0_ + filled_)
    Channels part_[1 << RowPrefix::kMaxShift];
};

// Running sum R_j(i) of row j for any column i (wrapped row j), per channel
// (C of them, the texture's): whole periods under repeat, the edge texel
// continued under clamp, nothing beyond the texture under black, and under
// mirror whole periods of 2 W texels, whose second half runs the row
// backwards: R(W + k) = total + (total - R(W - k)) for k in [0, W].
template <int C>
Channels row_sum(const MipMap& mip, const RowPrefix& rp, PrefixCursor<C>& prefix, int i, int j) {
    const int W = rp.width();
    if (i >= 0 && i <= W) return prefix(i, j);
    const Channels total = load_channels<C>(rp.total(j));
    switch (mip.wrap_u()) {
        case Wrap::Repeat: {
            const int q = static_cast<int>(std::floor(static_cast<double>(i) / W));
            return static_cast<double>(q) * total + prefix(i - q * W, j);
        }
        case Wrap::Clamp: {
            const Channels edge = widen(mip.level(0).at(i < 0 ? 0 : W - 1, j));
            return i < 0 ? static_cast<double>(i) * edge : total + static_cast<double>(i - W) * edge;
        }
        case Wrap::Black: return i < 0 ? Channels{0, 0, 0, 0} : total;
        case Wrap::Mirror: {
            const int q = static_cast<int>(std::floor(static_cast<double>(i) / (2 * W)));
            const int r = i - q * 2 * W;  // in [0, 2 W)
            if (r <= W) return static_cast<double>(2 * q) * total + prefix(r, j);
            return static_cast<double>(2 * q + 2) * total - prefix(2 * W - r, j);
        }
    }
    return total;  // not reached: every wrap is a case
}

// sample_reference for a texture of C channels. Flattened: the edge walk
// (coverage.h) is compiled for the baseline and cannot force the piece below,
// this copy's code, inline into itself; inlined here, it and the piece it
// calls at two places all are.
template <int C>
__attribute__((flatten)) Sample reference_box_mean(const MipMap& mip, const Footprint& fp) {
    const Vec2 s = texel_scale(mip, 0);
    const Quad q = fp.uv.scaled(s.x, s.y);
    const QuadRegion region = quad_region(q);
    const Box box = q.bounds();
    if (region.empty(box.extent())) return edge_mean(mip, 0, q);

    const RowPrefix& rp = mip.row_prefix();
    const int H = rp.height();
    // Running sums are taken relative to the column left of the quad: a per-row
    // constant integrates to zero around a closed loop, and this keeps the
    // terms small where the quad is far from column 0.
    const int i_ref = static_cast<int>(std::floor(box.lo_x));
    // The integral is of t - anchor, so a constant texture gives exactly zero
    // (running sums of one float value are exact in double) and the mean comes
    // back exactly as that value.
    const Vec2 c = fp.center();
    const Color4 anchor = mip.texel(0, static_cast<int>(std::floor(c.x * s.x)), static_cast<int>(std::floor(c.y * s.y)));
    const Channels anchor_d = widen(anchor);
    Channels integral = {0, 0, 0, 0};
    // D(i) = sum of (t - anchor) over columns i_ref .. i-1 of the current row.
    // Consecutive pieces of an edge mostly step one column within a row, so D
    // is carried along (exactly zero on a constant texture) and the row sums
    // are read only where the walk changes row or jumps.
    Channels D = {0, 0, 0, 0};
    int cur_row = -1, cur_i = 0;
    // The texel of the current piece minus the anchor.
    Channels t_minus_a = {0, 0, 0, 0};
    // Columns i_ref and i inside the texture, as they mostly are (under repeat
    // the batch shifts a footprint by whole periods to the first one), read
    // their texel in place, without the wrap rules, and, where every column's
    // running sums are kept, those too.
    const Level& l0 = mip.level(0);
    const int W = rp.width();
    const bool ref_in_place = rp.stride() == 1 && i_ref >= 0 && i_ref <= W;
    const Wrap wrap_v = mip.wrap_v();
    // Separate cursors for the two columns asked for at each row change.
    PrefixCursor<C> prefix_i(rp), prefix_ref(rp);
    // Pieces walked: the cost, which follows the perimeter in texels (up to
    // about 2^31 within uv_limit), so it is counted in 64 bits and the walk
    // asks every 2^16 pieces whether to stop.
    int64_t pieces = 0;
    double sign = 1;
    // The last piece's grid row, and where it wraps to (row_in: inside the texture).
    int last_j = 0, row = 0;
    bool row_in = wrap_index(row, H, wrap_v);
    // Columns [0, in_place) are read in place: all W where i_ref's sums are,
    // else none; from row 0's sums and texels, the rows' pitch and column
    // i_ref's offset.
    const unsigned in_place = ref_in_place ? W : 0;
    const double* const sums0 = ref_in_place ? rp.at(0, 0) : nullptr;
    const size_t sums_pitch = rp.row_pitch(), ref_offset = static_cast<size_t>(i_ref) * C;
    const Color4* const texels0 = &l0.at(0, 0);
    // Under repeat, column i one period beside the texture as k in [0, W)
    // (i in [0, W) as itself; any other as an index outside [0, W)).
    const bool repeat_u = mip.wrap_u() == Wrap::Repeat;
    auto column_in_period = [W](int i) { return static_cast<unsigned>(i) < static_cast<unsigned>(W) ? i : i < 0 ? i + W : i - W; };
    auto read_texel = [&](int i, int row) FFMIP_LANES_INLINE_ATTR {
        const Color4 t = i >= 0 && i < W ? l0.at(i, row) : mip.texel(0, i, row);
        t_minus_a = widen(t) - anchor_d;
    };
    auto piece = [&](int i, int j, Vec2 a, Vec2 b) {
        const double dy = (b.y - a.y) * sign;
        // Rare: the registers the pieces use stay theirs, not saved around this call.
        if (__builtin_expect((++pieces & 0xffff) == 0, 0)) check_interrupt();
        if (dy == 0) return;
        const double fx = 0.5 * (a.x + b.x) - i;
        if (j != last_j) {
            // Pieces mostly stay in a row: its wrap (a division under repeat
            // and mirror far from the texture) once per row change.
            last_j = j, row = j;
            row_in = wrap_index(row, H, wrap_v);
        }
        if (!row_in) {
            // Black outside the texture: t = 0 across the whole row.
            integral -= dy * anchor_d * ((i - i_ref) + fx);
            return;
        }
        if (row != cur_row || i != cur_i) {
            if (row == cur_row && i == cur_i + 1) {
                D += t_minus_a;
                read_texel(i, row);
            } else if (const int k = repeat_u ? column_in_period(i) : i;
                       static_cast<unsigned>(k) < in_place) {
                // Column i, or under repeat the column k one period from it,
                // and its texel in place (ref_in_place: i_ref too): row_sum's
                // sums, q whole rows and R(k), with q = 0 left out.
                const double* sums = sums0 + static_cast<size_t>(row) * sums_pitch;
                Channels at_i = load_channels<C>(sums + static_cast<size_t>(k) * C);
                if (k != i) at_i = static_cast<double>(i < 0 ? -1 : 1) * load_channels<C>(sums + W * C) + at_i;
                D = (at_i - load_channels<C>(sums + ref_offset)) - anchor_d * static_cast<double>(i - i_ref);
                t_minus_a = widen(texels0[static_cast<size_t>(row) * W + k]) - anchor_d;
            } else {
                D = (row_sum<C>(mip, rp, prefix_i, i, row) - row_sum<C>(mip, rp, prefix_ref, i_ref, row)) -
                    anchor_d * static_cast<double>(i - i_ref);
                read_texel(i, row);
            }
            cur_row = row, cur_i = i;
        }
        integral += dy * (D + t_minus_a * fx);
    };
    for (int l = 0; l < region.loops; ++l) {
        const Vec2* v = region.v[l];
        const int n = region.count[l];
        sign = region.area2[l] > 0 ? 1.0 : -1.0;
        LoopWalk edges;
        set_up_loop<simd::kDoubleLanes>(v, n, edges);
        for (int k = 0; k < n; ++k) walk(edges.edge(k), piece);
    }
    Sample r;
    r.path = FilterPath::Reference;
    for (int c = 0; c < C; ++c) r.color.v[c] = static_cast<float>(anchor.v[c] + integral[c] / region.area);
    r.texels = static_cast<int32_t>(std::min<int64_t>(pieces, INT32_MAX));
    return r;
}

}  // namespace

Sample sample_reference(const MipMap& mip, const Footprint& fp) {
    switch (mip.channels()) {
        case 1: return reference_box_mean<1>(mip, fp);
        case 2: return reference_box_mean<2>(mip, fp);
        case 3: return reference_box_mean<3>(mip, fp);
        default: return reference_box_mean<4>(mip, fp);
    }
}

Sample sample_supersample(const MipMap& mip, const Footprint& fp, int n) {
    const Vec2* p = fp.uv.p;
    Sample r;
    r.path = FilterPath::Supersample;
    // Stratum centres mapped bilinearly onto the quad: the same point set for any
    // starting corner or orientation.
    auto at = [&](int a, int b) {
        const double s = (a + 0.5) / n, t = (b + 0.5) / n;
        const Vec2 uv = lerp(lerp(p[0], p[1], s), lerp(p[3], p[2], s), t);
        return bilinear_at(mip, 0, uv, r.texels);
    };
    const Color4 first = at(0, 0);
    WeightedMean mean(first);
    for (int b = 0; b < n; ++b)
        for (int a = 0; a < n; ++a) mean.add(a == 0 && b == 0 ? first : at(a, b), 1.f);
    r.color = mean.mean();
    return r;
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
