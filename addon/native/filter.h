// Texture filtering of footprint batches: the modes, their options, and the
// one entry point that dispatches over a batch in parallel.
//
// Units: footprint corners are UV (u right, v up, [0, 1]^2 is the texture);
// inside the filters they become texel coordinates of the level at hand,
// x = u * width, y = v * height, so texel (i, j) is the square [i, i+1] x [j, j+1].
#pragma once

#include <cstdint>
#include <string>

#include "mipmap.h"
#include "tables.h"
#include "vec2.h"

namespace ffmip {

enum class Mode : uint8_t {
    Nearest,            // level 0, texel containing the quad's centre
    Bilinear,           // level 0, bilinear at the centre
    Trilinear,          // paper eqs 4-5, derivatives from the quad's edges
    FootprintAssembly,  // Schilling, Knittel & Strasser 1996 (paper eqs 6-7)
    FFM,                // Fast Footprint MIPmapping, one a x b window of M texels
    FFMAdaptive,        // the paper's section 3 policy
    FFMExact,           // FFM's level and window, exact coverage of the unsnapped quad
    EWA,                // Greene & Heckbert, Gaussian weights
    Reference,          // exact area mean of level-0 texels over the quad
    Supersample,        // n x n stratified bilinear samples at level 0
};

// Which path filtered a pixel (FilterResult.path).
enum class Path : uint8_t {
    Nearest = 1,
    Bilinear = 2,
    Trilinear = 3,
    FootprintAssembly = 4,
    FFM = 5,            // one window, table weights
    FFMTwoWindows = 6,  // two windows, up to 2 M texels (paper Fig. 6)
    FFMCollapsed = 7,   // snapped footprint had no area: see Collapsed
    FFMExact = 8,
    EWA = 9,
    Reference = 10,
    Supersample = 11,
    Degenerate = 12,   // (near-)zero-area footprint: length-weighted mean along its edges
    LevelFallback = 13,  // FFM window cannot hold the footprint even at the top level: trilinear
    FFMMidline = 14,   // thinner than FilterOptions::midline_width: the mean along its midline
    Invalid = 255,     // a corner is not finite: colour 0, level 0, no texels
};

// What FFM does with a footprint whose snapped corners enclose no area (they
// fall on one line or point, so the tables hold no weights for it).
enum class Collapsed : uint8_t {
    Midline,  // the unsnapped quad as a thin trapezoid: width-weighted mean along its midline
    Box,      // a box over the texels the snapped corners span
};

enum class ExactWindow : uint8_t {
    Eq11,  // eq 11's level with no fit step; the window grows to the quad's bounding cells
    Fit,   // FFM's own level and window (after the fit step)
};

struct FilterOptions {
    Mode mode = Mode::FFM;
    // FFM texel budget per window: 8, 16, 32 or 64.
    int M = 16;
    Snapping snapping = Snapping::Midpoint;
    // FFM weights as the paper's bytes (0..255) or as float coverage.
    bool byte_weights = true;
    // ffm_adaptive: a footprint whose trilinear square q^2 is at most this many
    // times its true area is near-isotropic and goes to trilinear.
    double isotropy_limit = 2.0;
    // ffm_adaptive: split a distorted footprint into two windows (2 M texels)
    // when that reaches a finer level than one window.
    bool two_windows = true;
    Collapsed collapsed = Collapsed::Midline;
    // ffm, ffm_adaptive: a footprint whose width at FFM's level (the mean of
    // its ends' widths across its midline) is below this many texels is
    // filtered along its midline as a collapsed one is, tables or not
    // (Path::FFMMidline). 0: only collapsed footprints, the paper's FFM otherwise.
    double midline_width = 0.0;
    ExactWindow exact_window = ExactWindow::Eq11;
    // EWA: longest ellipse axis at most this many times the shortest.
    double ewa_max_anisotropy = 16.0;
    // footprint_assembly: most probes per pixel (a power of two).
    int fa_max_probes = 16;
    // supersample: n for n x n samples.
    int supersample = 8;
    // worker threads at most; 0 = all hardware threads. A small batch takes
    // fewer (filter.cpp's pixels_per_worker).
    int threads = 0;
};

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
