// The paper's adaptive policy (section 3; ffm.h): bilinear for magnified
// footprints, trilinear for near-isotropic ones, FFM with one window or two
// (Fig. 6) for the rest.
#include <algorithm>

#include "coverage.h"
#include "ffm_internal.h"
#include "simd.h"

#include "isa_begin.h"

namespace ffmip::FFMIP_ISA_NS {

using namespace ffm;

void FFMFilter::prepare_adaptive_block(const Footprint* fp, int n, AdaptivePending* pending) const {
    using Step = AdaptivePending::Step;
    constexpr int kMaxBlock = 16;  // plan_block's
    FFMIP_DCHECK(n <= kMaxBlock);
    // The footprints that take FFM's step (in level-0 texels), planned
    // together once the block's steps are known: q0[j] is pixel index[j]'s.
    Quad q0[kMaxBlock];
    int index[kMaxBlock], count = 0;
    const Vec2 s = texel_scale(mip_, 0);
    for (int k = 0; k < n; ++k) {
        AdaptivePending& next = pending[k];
        next.fp = fp[k];
        const Vec2 r1 = next.fp.r1(), r2 = next.fp.r2();
        const Vec2 a{r1.x * s.x, r1.y * s.y}, b{r2.x * s.x, r2.y * s.y};
        next.la = length(a), next.lb = length(b);
        const double q = std::max(next.la, next.lb);
        // Smaller than a level-0 texel: bilinear at level 0.
        if (!(q > 1)) {
            next.step = Step::Bilinear;
            continue;
        }
        // Near-isotropic: trilinear's square q x q is close to the true area.
        next.q0 = to_level0(mip_, next.fp.uv);
        const double area = polygon_area(next.q0.p, 4);
        if (q * q <= opt_.isotropy_limit * area) {
            next.step = Step::Trilinear;
            prepare_trilinear(mip_, next);
            continue;
        }
        q0[count] = next.q0, index[count++] = k;
    }
    if (count == 0) return;
    // Whole lane groups: the last footprint again in the lanes past count.
    const int lanes = (count + simd::kDoubleLanes - 1) / simd::kDoubleLanes * simd::kDoubleLanes;
    for (int j = count; j < lanes; ++j) q0[j] = q0[count - 1];
    Plan window[kMaxBlock];
    bool planned[kMaxBlock];
    plan_block(nullptr, lanes, true, q0, window, planned);
    for (int j = 0; j < count; ++j) {
        AdaptivePending& next = pending[index[j]];
        next.step = planned[j] ? Step::FFM : Step::Fallback;
        next.plan = window[j];
    }
}

Sample FFMFilter::finish_adaptive(const AdaptivePending& pending) {
    using Step = AdaptivePending::Step;
    switch (pending.step) {
        case Step::Bilinear: return sample_bilinear(mip_, pending.fp);
        case Step::Trilinear: return finish_trilinear(mip_, pending);
        case Step::Fallback: return level_fallback(mip_, pending.fp);
        case Step::FFM: break;
    }
    const Quad& q0 = pending.q0;
    const Plan& one = pending.plan;
    const double la = pending.la, lb = pending.lb;
    // Level 0 has no finer level to reach: such footprints stop here without
    // planning two halves. Only the most distorted footprints are tried with
    // two (two_window_limit, the same q^2 / area test as isotropy_limit): the
    // paper spends 2 M texels on about a third of its FFM pixels (Fig. 9).
    const double lq = std::max(la, lb);
    if (opt_.two_windows && one.level > 0 && lq * lq > opt_.two_window_limit * polygon_area(q0.p, 4)) {
        // Two windows (Fig. 6): halves cut across the longer pair of edges, each
        // filtered with its own M-texel window, when that reaches a finer level.
        const Vec2* p = q0.p;
        // Midpoints as (a + b) / 2, the same bits whichever corner comes first.
        const Vec2 m01 = (p[0] + p[1]) * 0.5, m32 = (p[3] + p[2]) * 0.5;
        const Vec2 m12 = (p[1] + p[2]) * 0.5, m03 = (p[0] + p[3]) * 0.5;
        // On equal lengths (mirror-image derivatives) the cut whose sorted
        // midpoint pair comes first (x, then y), so labels do not decide.
        Quad h[2];
        if (la != lb ? la > lb : !segment_less(m12, m03, m01, m32)) {
            h[0] = {{p[0], m01, m32, p[3]}};
            h[1] = {{m01, p[1], p[2], m32}};
        } else {
            h[0] = {{p[0], p[1], m12, m03}};
            h[1] = {{m03, m12, p[2], p[3]}};
        }
        // Each half must reach a finer level; both are planned in one lane group.
        Plan ph[2];
        bool planned[2];
        plan_quads(h, 2, true, ph, planned);
        auto finer = [&](int k) { return planned[k] && ph[k].level < one.level; };
        if (finer(0) && finer(1)) {
            const Sample s0 = execute(ph[0], h[0]), s1 = execute(ph[1], h[1]);
            const double a0 = polygon_area(h[0].p, 4), a1 = polygon_area(h[1].p, 4);
            const float f = a0 + a1 > 0 ? static_cast<float>(a1 / (a0 + a1)) : 0.5f;
            Sample r;
            r.color = lerp(s0.color, s1.color, f);
            r.level = s0.level + (s1.level - s0.level) * f;
            r.texels = s0.texels + s1.texels;
            r.path = FilterPath::FFMTwoWindows;
            return r;
        }
    }
    return execute(one, q0);
}

}  // namespace ffmip::FFMIP_ISA_NS

#include "isa_end.h"
