// Texture filtering of footprint batches: the one entry point that dispatches
// over a batch in parallel (the options it takes: options.h).
//
// Units: footprint corners are UV (u right, v up, [0, 1]^2 is the texture);
// inside the filters they become texel coordinates of the level at hand,
// x = u * width, y = v * height, so texel (i, j) is the square [i, i+1] x [j, j+1].
#pragma once

#include <cstdint>

#include "mipmap.h"
#include "options.h"

namespace ffmip {

struct FilterOutput {
    float* colors;     // N x channels
    float* level;      // N
    int32_t* texels;   // N
    uint8_t* path;     // N
};

// Workers filter_batch() gives a batch of n pixels in `mode` now: `threads` at
// most (0: one per hardware thread), fewer for a small batch, the fewer while
// the pool's threads sleep (parallel.h's workers_polling()).
int batch_workers(int64_t n, Mode mode, int threads);

// Filters n footprints. quads: n x 4 x 2 UV corners (float64). Runs without
// touching Python; callers release the GIL around it.
void filter_batch(const MipMap& mip, const double* quads, int64_t n, const FilterOptions& opt,
                  const FilterOutput& out);

// Whether the paper's border-premise structure holds both triangles that FFM
// looks up for each footprint, with FFM's level, window and snapping: per
// footprint 0 held, 1 missed, 2 no lookup (invalid corners, or no level fits).
void paper_premise_batch(const MipMap& mip, const double* quads, int64_t n, int M, Snapping snapping,
                         int threads, uint8_t* result);

}  // namespace ffmip
