// What a per-pixel filter returns, and the filter families other than FFM
// (ffm.h), one family a file; filter.cpp dispatches to them.
#pragma once

#include <cstdint>

#include "isa.h"
#include "color.h"
#include "footprint.h"
#include "mipmap.h"
#include "options.h"

namespace ffmip::FFMIP_ISA_NS {

// What one filter returns for one pixel.
struct Sample {
    Color4 color;
    float level = 0.f;    // MIP level used, fractional where two are blended
    int32_t texels = 0;   // texels fetched
    FilterPath path = FilterPath::Invalid;
};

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

}  // namespace ffmip::FFMIP_ISA_NS
