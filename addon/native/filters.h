// Per-pixel filters, one family a file; filter.cpp dispatches to them.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include "color.h"
#include "filter.h"
#include "footprint.h"
#include "mipmap.h"
#include "tables.h"

namespace ffmip {

// What one filter returns for one pixel.
struct Sample {
    Color4 color;
    float level = 0.f;    // MIP level used, fractional where two are blended
    int32_t texels = 0;   // texels fetched
    FilterPath path = FilterPath::Invalid;
};

// Asks the memory system for the cache line holding address; no effect
// where the compiler has no way to.
inline void prefetch(const void* address) {
#if defined(__GNUC__) || defined(__clang__)
    __builtin_prefetch(address);
#else
    (void)address;
#endif
}

// Nearest, bilinear and trilinear, and the sampling primitives the other
// filters build on, are inline in sampling.h.

// What sampling.h's prepare_trilinear() leaves for finish_trilinear().
struct TrilinearPending {
    Footprint fp;  // filled by the batch
    double lambda;
    Vec2 uv;
};

// ---- Exact integrals (reference.cpp) ------------------------------------------------

// Exact box mean of level 0 over the quad; Degenerate path for zero area.
Sample sample_reference(const MipMap& mip, const Footprint& fp);
// Length-weighted mean of level l along the quad's four edges (q in texel
// coordinates of l): a quad with no area has collapsed onto segments, and as a
// thin quad flattens its box mean tends to the mean along them. Points give
// the texel they lie in.
Sample edge_mean(const MipMap& mip, int l, const Quad& q);
Sample sample_supersample(const MipMap& mip, const Footprint& fp, int n);

// ---- Anisotropic baselines (footprint_assembly.cpp, ewa.cpp) ------------------------

Sample sample_footprint_assembly(const MipMap& mip, const Footprint& fp, int max_probes);
Sample sample_ewa(const MipMap& mip, const Footprint& fp, double max_anisotropy);

// ---- Fast Footprint MIPmapping (ffm.cpp) ---------------------------------------------

// Holds the tables one batch uses, resolved from the process-wide cache the
// first time a pixel needs each shape; shared by the batch's threads.
class FFMFilter {
  public:
    FFMFilter(const MipMap& mip, const FilterOptions& opt);

    // Level, window and snapped corners of one footprint.
    struct Plan {
        int level = 0;
        int shape = -1;     // index into shapes_
        int a = 0, b = 0;   // window texels along u, v
        int x0 = 0, y0 = 0; // window's lower-left texel in the level
        int gx[4] = {}, gy[4] = {};  // snapped corners in window grid coordinates
        int pos[4] = {};    // snap position of each corner (TableSpec numbering)
        int extent[2] = {}; // grid positions the snapped corners span along u, v, minus one
    };

    // FFM as the paper describes it, in two steps: prepare() plans a pixel and
    // asks for its window's rows, finish() filters it. A batch prepares each
    // pixel one ahead of finishing it: a pixel takes about a thousand
    // instructions, more than the processor looks ahead, so without this the
    // window's first load waited on memory in every pixel of a random set.
    struct Pending {
        Footprint fp;  // filled by the batch
        Quad q0;       // fp in level-0 texels
        Plan plan;
        bool planned;  // false: the window fits at no level
    };
    void prepare(Pending& next) const;
    Sample finish(const Pending& pending);

    // The adaptive policy (section 3) in the same two steps: prepare_adaptive()
    // picks the pixel's filter and asks for the texels it reads first (the
    // bilinear or trilinear taps, or FFM's window), finish_adaptive() filters.
    struct AdaptivePending : TrilinearPending {  // lambda, uv: the trilinear step's
        enum class Step : uint8_t { Bilinear, Trilinear, FFM, Fallback } step;
        Quad q0;         // fp in level-0 texels (FFM)
        Plan plan;       // FFM's single window
        double la, lb;   // derivative lengths in level-0 texels (FFM)
    };
    void prepare_adaptive(AdaptivePending& next) const;
    Sample finish_adaptive(const AdaptivePending& pending);
    Sample exact(const Footprint& fp);
    // 0: the paper's structure holds both triangles, 1: it misses one, 2: no
    // table lookup (the window fits at no level).
    uint8_t paper_premise(const Footprint& fp);

  private:
    bool plan(const Quad& q0, bool fit, Plan& p) const;
    // Asks for the rows of p's window, where it lies inside the level (across
    // an edge the wrap rules read it, texel by texel).
    void prefetch_window(const Plan& p) const;
    // Filters the planned window with table weights, or along the midline of
    // q0 (the unsnapped quad in level-0 texels) where it is collapsed or thin.
    Sample execute(const Plan& p, const Quad& q0);
    const WeightTable& table(int shape);
    // q0 (level-0 texels) in the texels of level l.
    Quad at_level(const Quad& q0, int l) const { return q0.scaled(level_scale_[l].x, level_scale_[l].y); }

    const MipMap& mip_;
    const FilterOptions& opt_;
    // A table shape a x b (powers of two) and the exact factors plan() uses.
    struct Shape {
        int a, b;
        double inv_a, inv_b, a_over_b, b_over_a;
    };
    std::vector<Shape> shapes_;
    std::vector<Vec2> level_scale_;  // level-l texels per level-0 texel, per axis
    std::atomic<const WeightTable*> tables_[8] = {};
};

}  // namespace ffmip
