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

#include "coverage.h"
#include "parallel.h"
#include "sampling.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS {

namespace {

// Running sum R_j(i) of row j for any column i (wrapped row j), per channel
// (C of them, the texture's): whole periods under repeat, the edge texel
// continued under clamp, nothing beyond the texture under black, and under
// mirror whole periods of 2 W texels, whose second half runs the row
// backwards: R(W + k) = total + (total - R(W - k)) for k in [0, W].
template <int C>
void row_sum(const MipMap& mip, const RowPrefix& rp, int i, int j, double* out) {
    const int W = rp.width();
    if (i >= 0 && i <= W) {
        rp.sum<C>(i, j, out);
        return;
    }
    const double* total = rp.total(j);
    double part[C];
    switch (mip.wrap_u()) {
        case Wrap::Repeat: {
            const int q = static_cast<int>(std::floor(static_cast<double>(i) / W));
            rp.sum<C>(i - q * W, j, part);
            for (int c = 0; c < C; ++c) out[c] = q * total[c] + part[c];
            return;
        }
        case Wrap::Clamp: {
            const Color4& edge = mip.level(0).at(i < 0 ? 0 : W - 1, j);
            for (int c = 0; c < C; ++c) out[c] = i < 0 ? i * double(edge.v[c]) : total[c] + (i - W) * double(edge.v[c]);
            return;
        }
        case Wrap::Black:
            for (int c = 0; c < C; ++c) out[c] = i < 0 ? 0.0 : total[c];
            return;
        case Wrap::Mirror: {
            const int q = static_cast<int>(std::floor(static_cast<double>(i) / (2 * W)));
            const int r = i - q * 2 * W;  // in [0, 2 W)
            if (r <= W) {
                rp.sum<C>(r, j, part);
                for (int c = 0; c < C; ++c) out[c] = 2 * q * total[c] + part[c];
            } else {
                rp.sum<C>(2 * W - r, j, part);
                for (int c = 0; c < C; ++c) out[c] = (2 * q + 2) * total[c] - part[c];
            }
            return;
        }
    }
}

}  // namespace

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

// sample_reference for a texture of C channels: the channel loops below, with
// C fixed, unroll.
template <int C>
Sample reference_box_mean(const MipMap& mip, const Footprint& fp) {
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
    double integral[4] = {0, 0, 0, 0};
    Sample r;
    r.path = FilterPath::Reference;
    // D(i) = sum of (t - anchor) over columns i_ref .. i-1 of the current row.
    // Consecutive pieces of an edge mostly step one column within a row, so D
    // is carried along (exactly zero on a constant texture) and the row sums
    // are read only where the walk changes row or jumps.
    double D[4] = {0, 0, 0, 0}, sum[4], base[4];
    int cur_row = -1, cur_i = 0;
    // In double once: the anchor, and the texel of the current piece minus it.
    double anchor_d[4], t_minus_a[4] = {0, 0, 0, 0};
    for (int c = 0; c < 4; ++c) anchor_d[c] = anchor.v[c];
    // Columns i_ref and i inside the texture, as they mostly are (under repeat
    // the batch shifts a footprint by whole periods to the first one), read
    // their texel in place, without the wrap rules, and, where every column's
    // running sums are kept, those too.
    const Level& l0 = mip.level(0);
    const int W = rp.width();
    const bool ref_in_place = rp.stride() == 1 && i_ref >= 0 && i_ref <= W;
    // Pieces walked: the cost, which follows the perimeter in texels (up to
    // about 2^31 within uv_limit), so it is counted in 64 bits and the walk
    // asks every 2^16 pieces whether to stop.
    int64_t pieces = 0;
    auto read_texel = [&](int i, int row) {
        const Color4 t = i >= 0 && i < W ? l0.at(i, row) : mip.texel(0, i, row);
        for (int c = 0; c < C; ++c) t_minus_a[c] = double(t.v[c]) - anchor_d[c];
    };
    for (int l = 0; l < region.loops; ++l) {
        const Vec2* v = region.v[l];
        const int n = region.count[l];
        const double sign = signed_area2(v, n) > 0 ? 1.0 : -1.0;
        for (int k = 0; k < n; ++k)
            walk_segment(v[k], v[(k + 1) % n], [&](int i, int j, Vec2 a, Vec2 b) {
                const double dy = (b.y - a.y) * sign;
                if ((++pieces & 0xffff) == 0) check_interrupt();
                if (dy == 0) return;
                const double fx = 0.5 * (a.x + b.x) - i;
                int row = j;
                if (!wrap_index(row, H, mip.wrap_v())) {
                    // Black outside the texture: t = 0 across the whole row.
                    for (int c = 0; c < C; ++c) integral[c] -= dy * anchor_d[c] * ((i - i_ref) + fx);
                    return;
                }
                if (row == cur_row && i == cur_i + 1) {
                    for (int c = 0; c < C; ++c) D[c] += t_minus_a[c];
                    read_texel(i, row);
                } else if (row != cur_row || i != cur_i) {
                    const double *at_i = sum, *at_ref = base;
                    if (ref_in_place && i >= 0 && i <= W) {
                        at_i = rp.at(i, row), at_ref = rp.at(i_ref, row);
                    } else {
                        row_sum<C>(mip, rp, i, row, sum);
                        row_sum<C>(mip, rp, i_ref, row, base);
                    }
                    for (int c = 0; c < C; ++c) D[c] = (at_i[c] - at_ref[c]) - anchor_d[c] * (i - i_ref);
                    read_texel(i, row);
                }
                cur_row = row, cur_i = i;
                for (int c = 0; c < C; ++c) integral[c] += dy * (D[c] + t_minus_a[c] * fx);
            });
    }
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
