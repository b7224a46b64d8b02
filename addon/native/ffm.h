// Fast Footprint MIPmapping (Huettner & Strasser 1999) and the variants built
// on its level and window choice: the per-pixel filter the batch runs for
// ffm, ffm_adaptive and ffm_exact.
//
// Per pixel: pick the table shape a x b (a b = M) and the level at which an
// a x b window holds the snapped footprint (eqs 8-11 plus the fit step), snap
// the corners, split the snapped quad into two triangles, look their coverage
// vectors up and filter the window with their sum (eq 13), divided by the sum
// of the weights so that byte weights carry no bias.
//
// The implementation is in parts, one concept a file:
//   ffm_plan.cpp       the plan: level, table shape and snapped corners
//   ffm_window.cpp     the window and its tables: triangle split, eq 13
//   ffm_collapsed.cpp  footprints the tables cannot resolve: midline and box means
//   ffm_adaptive.cpp   the paper's section 3 policy, two windows included
//   ffm_exact.cpp      exact coverage of the unsnapped quad at FFM's level
// with what they share in ffm_internal.h (the window prefetch among it).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "isa.h"
#include "footprint.h"
#include "mipmap.h"
#include "options.h"
#include "sample.h"
#include "tables.h"
#include "vec2.h"

namespace ffmip::FFMIP_ISA_NS {

// Holds the tables one batch uses, resolved from the process-wide cache the
// first time a pixel needs each shape and kept until the batch ends; shared by
// the batch's threads.
class FFMFilter {
  public:
    FFMFilter(const MipMap& mip, const FilterOptions& opt);

    // Level, window and snapped corners of one footprint.
    // Twenty ints, in the order plan_lanes (ffm_plan.cpp) stores them: a
    // lane group's plans are written from lanes four fields at a time.
    struct Plan {
        int level = 0;
        int shape = -1;     // index into shapes_
        int a = 0, b = 0;   // window texels along u, v
        int x0 = 0, y0 = 0; // window's lower-left texel in the level
        int extent[2] = {}; // grid positions the snapped corners span along u, v, minus one
        int gx[4] = {}, gy[4] = {};  // snapped corners in window grid coordinates
        int pos[4] = {};    // snap position of each corner (TableSpec numbering)
    };

    // Eq 9's two table shapes around a footprint's a* (indices into shapes_),
    // eq 11's level of each, and whether the second's aspect is the nearer.
    struct Candidates {
        int i0, i1, level0, level1;
        bool second_nearer;
    };

    // FFM on a block of N pixels (filter.cpp's run_blocks, N a multiple of
    // simd::kDoubleLanes): plan() works out the block's levels and windows
    // (bounds, candidate shapes, eq 11's levels and the first level's snap
    // and fit in lanes, any further levels per pixel), prefetch(k) asks for
    // pixel k's window, finish(k) filters it. The fp the plan is given must
    // stay in place until the block is finished.
    template <int N>
    struct Plans {
        const Footprint* fp = nullptr;  // the block's footprints
        Quad q0[N];                     // fp[k] in level-0 texels
        Plan window[N];
        bool planned[N];                // false: the window fits at no level

        void plan(const FFMFilter& f, const Footprint* block) {
            fp = block;
            f.plan_block(block, N, true, q0, window, planned);
        }
        void prefetch(const FFMFilter& f, int k) const {
            if (planned[k]) f.prefetch_window(window[k]);
        }
        Sample finish(FFMFilter& f, int k) const { return f.finish(fp[k], planned[k], window[k], q0[k]); }
    };
    // ffm_exact on a block of N pixels, as Plans: the block's levels planned
    // together (with the fit step where exact_window asks for it), each pixel's
    // exact coverage at its level filtered on its own.
    template <int N>
    struct ExactPlans : Plans<N> {
        void plan(const FFMFilter& f, const Footprint* block) {
            this->fp = block;
            f.plan_block(block, N, f.opt_.exact_window == ExactWindow::Fit, this->q0, this->window, this->planned);
        }
        void prefetch(const FFMFilter&, int) const {}
        Sample finish(FFMFilter& f, int k) const {
            return f.exact(this->fp[k], this->planned[k], this->window[k], this->q0[k]);
        }
    };

    // The adaptive policy (section 3) in three steps: prepare_adaptive_block()
    // picks each pixel's filter, prefetch_adaptive() asks for the texels it
    // reads first (the bilinear or trilinear taps, or FFM's window),
    // finish_adaptive() filters.
    struct AdaptivePending : TrilinearPending {  // lambda, uv: the trilinear step's
        enum class Step : uint8_t { Bilinear, Trilinear, FFM, Fallback } step;
        Quad q0;         // fp in level-0 texels (FFM)
        Plan plan;       // FFM's single window
        double la, lb;   // derivative lengths in level-0 texels (FFM)
    };
    // The steps of fp[0..n) into pending[0..n) (n as plan_block takes).
    void prepare_adaptive_block(const Footprint* fp, int n, AdaptivePending* pending) const;
    void prefetch_adaptive(const AdaptivePending& pending) const;
    Sample finish_adaptive(const AdaptivePending& pending);
    // The adaptive policy on a block of N pixels, as Plans: each pixel's step
    // picked on its own, the FFM ones planned together (plan_block).
    template <int N>
    struct AdaptivePlans {
        AdaptivePending pending[N];

        void plan(const FFMFilter& f, const Footprint* block) { f.prepare_adaptive_block(block, N, pending); }
        void prefetch(const FFMFilter& f, int k) const { f.prefetch_adaptive(pending[k]); }
        Sample finish(FFMFilter& f, int k) const { return f.finish_adaptive(pending[k]); }
    };
    // 0: the paper's structure holds both triangles, 1: it misses one, 2: no
    // table lookup (the window fits at no level).
    uint8_t paper_premise(const Footprint& fp);

  private:
    // One footprint's plan (q0 in level-0 texels): plan_block's lane code on
    // one lane group, so that every caller gets the same plan.
    bool plan(const Quad& q0, bool fit, Plan& p) const;
    // The plans of q0[0..n) (level-0 texels) in one lane group: n up to
    // simd::kDoubleLanes, which is 2 at least (ffm_adaptive's two halves).
    void plan_quads(const Quad* q0, int n, bool fit, Plan* p, bool* planned) const;
    // Plans::plan: fp[0..n) to q0[0..n) and their plans, with the fit step
    // where fit (n a multiple of simd::kDoubleLanes, at most 16); with fp
    // null, the plans of the level-0 quads q0[0..n) as given.
    void plan_block(const Footprint* fp, int n, bool fit, Quad* q0, Plan* window, bool* planned) const;
    // The plan p of footprint k of the lanes r (ffm_plan.cpp's PlanLanes), q0
    // in level-0 texels: as the lanes wrote it, or where they left it to the
    // search, search()'s.
    template <class Lanes>
    bool finish_plan(const Quad& q0, const Lanes& r, int k, Plan& p) const;
    // The fit step's search for q0 with candidates c, from level `from` on.
    bool search(const Quad& q0, const Candidates& c, int from, Plan& p) const;
    // p's shape and level.
    void choose(int shape, int l, Plan& p) const;
    // Plans::finish: the planned window's sample, or trilinear where none fits.
    Sample finish(const Footprint& fp, bool planned, const Plan& p, const Quad& q0);
    Sample fallback(const Footprint& fp) const;  // level_fallback, out of line
    // ExactPlans::finish: the exact coverage of q0 (fp in level-0 texels) at
    // p's level, or trilinear where no window fits.
    Sample exact(const Footprint& fp, bool planned, const Plan& p, const Quad& q0);
    // Asks for the rows of p's window, where it lies inside the level (across
    // an edge the wrap rules read it, texel by texel).
    void prefetch_window(const Plan& p) const;
    // Filters the planned window with table weights, or along the midline of
    // q0 (the unsnapped quad in level-0 texels) where it is collapsed or thin.
    Sample execute(const Plan& p, const Quad& q0);
    // Whether every corner of p snapped into one texel (midpoint snapping):
    // the quad collapses onto that texel's centre, and its midline or box
    // mean is that texel (common among magnified footprints).
    bool one_texel(const Plan& p) const;
    // That texel's sample (FilterPath::FFMCollapsed).
    Sample texel_sample(const Plan& p) const;
    // execute()'s midline test, table lookup and collapsed path, apart from
    // its cheap one-texel exit so that the exit does not pay for their registers.
    __attribute__((noinline)) Sample execute_window(const Plan& p, const Quad& q0);
    const WeightTable& table(int shape);
    // q0 (level-0 texels) in the texels of level l.
    Quad at_level(const Quad& q0, int l) const { return q0.scaled(level_scale_[l].x, level_scale_[l].y); }

    const MipMap& mip_;
    const FilterOptions& opt_;
    // A table shape a x b (powers of two), its snap positions along u and v
    // for the batch's snapping, and the exact factors plan() uses.
    struct Shape {
        int a, b;
        int grid_w, grid_h;
        double inv_a, inv_b, a_over_b, b_over_a;
    };
    std::vector<Shape> shapes_;
    std::vector<Vec2> level_scale_;  // level-l texels per level-0 texel, per axis
    // The batch's tables: held_ owns each (a reference taken from the cache, so
    // that clearing the cache mid-batch frees nothing this batch reads), and
    // tables_ is the lock-free view the pixels read once it is set.
    std::atomic<const WeightTable*> tables_[8] = {};
    std::shared_ptr<const WeightTable> held_[8];
    std::mutex held_mutex_;  // guards held_'s first assignment
};

}  // namespace ffmip::FFMIP_ISA_NS
