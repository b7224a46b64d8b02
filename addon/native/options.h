// The options of one filter call, field by field: this header is their manual.
//
// Every field is listed once, in FFMIP_FILTER_OPTION_FIELDS below, with its
// type, default, allowed range and meaning. The struct FilterOptions, its
// Python attributes (ffmip._native.FilterOptions) and the metadata that
// ffmip._native.filter_option_fields() returns are all generated from that
// list, so they cannot drift apart. Python's ffmip layer checks every range
// before a call; the bindings re-check them (bad values never reach a filter).
//
// Units: "texels" are texels of the MIP level at hand unless a field says
// otherwise; float fields must be finite.
#pragma once

#include <cstdint>
#include <iterator>
#include <limits>

namespace ffmip {

// ---- The enumerated options ---------------------------------------------------------
// Each enum's k...Names lists its Python member names in value order (the
// values are 0, 1, 2, ...); the bindings bind the enums from them.

// The filter a call runs. Python: "nearest", "bilinear", ... (ffmip.MODES).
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
inline constexpr const char* kModeNames[] = {
    "nearest", "bilinear", "trilinear", "footprint_assembly", "ffm",
    "ffm_adaptive", "ffm_exact", "ewa", "reference", "supersample",
};

// Where FFM moves a footprint's corners before the table lookup.
enum class Snapping : uint8_t {
    Midpoint,  // MS: a corner moves to the mid-point of the texel it lies in (a b positions)
    Integer,   // I: a corner moves to the nearest texel-grid corner ((a + 1) (b + 1) positions)
};
inline constexpr const char* kSnappingNames[] = {"midpoint", "integer"};

// What FFM does with a footprint whose snapped corners enclose no area (they
// fall on one line or point, so the tables hold no weights for it).
enum class Collapsed : uint8_t {
    Midline,  // the unsnapped quad as a thin trapezoid: width-weighted mean along its midline
    Box,      // a box over the texels the snapped corners span
};
inline constexpr const char* kCollapsedNames[] = {"midline", "box"};

// ffm_exact's level and window.
enum class ExactWindow : uint8_t {
    Eq11,  // eq 11's level with no fit step; the window grows to the quad's bounding cells
    Fit,   // FFM's own level and window (after the fit step)
};
inline constexpr const char* kExactWindowNames[] = {"eq11", "fit"};

// The precision of FFM's table weights.
enum class Weights : uint8_t {
    Byte,   // the paper's bytes, 0..255 for a whole texel
    Float,  // float coverage, fractions of a texel
};
inline constexpr const char* kWeightsNames[] = {"byte", "float"};

// Which path filtered a pixel (FilterResult.path; Python ffmip.FilterPath).
enum class FilterPath : uint8_t {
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
    Degenerate = 12,     // (near-)zero-area footprint: length-weighted mean along its edges
    LevelFallback = 13,  // FFM window cannot hold the footprint even at the top level: trilinear
    FFMMidline = 14,     // thinner than FilterOptions::midline_width: the mean along its midline
    Invalid = 255,       // a corner is not finite: colour 0, level 0, no texels
};

// Named combinations of ffm_adaptive's fields (FilterOptions::preset).
enum class Preset : uint8_t {
    None,  // the fields as given (their defaults: the paper's policy, Fig. 9's distribution)
    Best,  // the combination benchmarks/adaptive_policy.py measured best: see with_preset()
};
inline constexpr const char* kPresetNames[] = {"none", "best"};

// ---- Integer choices and bounds -----------------------------------------------------

// An int field's allowed values where they are a set rather than a range.
struct IntChoices {
    const int* values = nullptr;  // nullptr: any value in the field's range
    int count = 0;
};
// FFM's texel budgets per window, the table sizes built (tables.h's valid_M()).
inline constexpr int kWindowTexels[] = {8, 16, 32, 64};
inline constexpr IntChoices kWindowTexelChoices{kWindowTexels, static_cast<int>(std::size(kWindowTexels))};
inline constexpr IntChoices kAnyInt{};
// A bound that is not there (the field is unbounded on that side).
inline constexpr double kUnbounded = std::numeric_limits<double>::quiet_NaN();

// ---- The fields ---------------------------------------------------------------------
// X(type, name, default, minimum, maximum, int choices, doc): minimum and
// maximum are inclusive; kUnbounded where there is none. Enum fields take any
// of their enum's values, bools either.
#define FFMIP_FILTER_OPTION_FIELDS(X)                                                           \
    X(Mode, mode, Mode::FFM, kUnbounded, kUnbounded, kAnyInt,                                   \
      "The filter, one of Mode (ffmip.MODES).")                                                 \
    X(int, M, 16, kUnbounded, kUnbounded, kWindowTexelChoices,                                  \
      "FFM's texel budget per window (ffm, ffm_adaptive, ffm_exact): 8, 16, 32 or 64; "         \
      "the window is a x b texels, a b = M, a and b powers of two >= 2.")                       \
    X(Snapping, snapping, Snapping::Midpoint, kUnbounded, kUnbounded, kAnyInt,                  \
      "FFM's corner snapping: midpoint (MS, the mid-point of the texel a corner lies in) "      \
      "or integer (I, the nearest texel-grid corner; more accurate, larger tables).")           \
    X(Weights, weights, Weights::Byte, kUnbounded, kUnbounded, kAnyInt,                         \
      "FFM's table weights: byte (the paper's 0..255 per texel) or float (float coverage).")    \
    X(double, isotropy_limit, 12.0, 1.0, kUnbounded, kAnyInt,                                   \
      "ffm_adaptive: a footprint whose trilinear square q^2 (q the longer derivative, in "      \
      "level-0 texels) is at most this many times its area is near-isotropic and goes to "      \
      "trilinear. A ratio, no unit; the default gives the paper's Fig. 9 distribution "         \
      "(about 90% trilinear on the checkerboard plane).")                                       \
    X(bool, two_windows, true, kUnbounded, kUnbounded, kAnyInt,                                 \
      "ffm_adaptive: split a distorted footprint into two windows (2 M texels) when its "       \
      "distortion exceeds two_window_limit and each half reaches a finer level than one "       \
      "window.")                                                                                \
    X(double, two_window_limit, 24.0, 1.0, kUnbounded, kAnyInt,                                 \
      "ffm_adaptive with two_windows: only a footprint whose q^2 is more than this many "       \
      "times its area (as isotropy_limit measures it) is tried with two windows; at most "      \
      "isotropy_limit: every distorted one. A ratio, no unit; the default gives the "           \
      "paper's share of two-window pixels (about 3%).")                                         \
    X(Preset, preset, Preset::None, kUnbounded, kUnbounded, kAnyInt,                            \
      "ffm_adaptive: none, the fields as given; best, the combination measured best by "        \
      "benchmarks/adaptive_policy.py (the Pareto front of RMSE and time on the standard sets "  \
      "and the demo scene), which sets isotropy_limit 1.5, two_window_limit 16, snapping "      \
      "midpoint and midline_width 1 whatever they are given as.")                               \
    X(Collapsed, collapsed, Collapsed::Midline, kUnbounded, kUnbounded, kAnyInt,                \
      "ffm, ffm_adaptive: what to do where snapping leaves a footprint no area "                \
      "(FilterPath.FFM_COLLAPSED): midline, the width-weighted mean along the unsnapped "       \
      "quad's midline at FFM's level; box, a box over the texels the snapped corners span.")    \
    X(double, midline_width, 0.0, 0.0, kUnbounded, kAnyInt,                                     \
      "ffm, ffm_adaptive: a footprint narrower than this many texels at FFM's level (the "      \
      "mean of its ends' widths across its midline) is filtered along its midline as a "        \
      "collapsed one is, tables or not (FilterPath.FFM_MIDLINE); 0: only collapsed "            \
      "footprints, the paper's FFM otherwise.")                                                 \
    X(ExactWindow, exact_window, ExactWindow::Eq11, kUnbounded, kUnbounded, kAnyInt,            \
      "ffm_exact's level: eq11 (eq 11's level, the window grown to the quad's cells, up to "    \
      "(a+1)(b+1) texels) or fit (FFM's own level and window).")                                \
    X(double, ewa_max_anisotropy, 16.0, 1.0, 1024.0, kAnyInt,                                   \
      "ewa: the longest ellipse axis at most this many times the shortest (a ratio).")          \
    X(int, fa_max_probes, 16, 1, 1024, kAnyInt,                                                 \
      "footprint_assembly: the most probes per pixel.")                                         \
    X(int, supersample, 8, 1, 256, kAnyInt,                                                     \
      "supersample: n for n x n stratified bilinear samples per pixel.")                        \
    X(int, threads, 0, 0, kUnbounded, kAnyInt,                                                  \
      "Worker threads at most; 0: one per hardware thread. A small batch takes fewer; "         \
      "results are bit-identical for any count.")

// What one filter call does; a default-constructed value is ffmip.filter()'s defaults.
struct FilterOptions {
#define FFMIP_DECLARE_FIELD(type, name, default_value, minimum, maximum, choices, doc) \
    type name = default_value;
    FFMIP_FILTER_OPTION_FIELDS(FFMIP_DECLARE_FIELD)
#undef FFMIP_DECLARE_FIELD
};

// The options a filter call runs with: opt with its preset's fields set
// (ffm_adaptive only; any other mode ignores the preset).
inline FilterOptions with_preset(FilterOptions opt) {
    if (opt.mode == Mode::FFMAdaptive && opt.preset == Preset::Best) {
        opt.isotropy_limit = 1.5;
        opt.two_window_limit = 16.0;
        opt.snapping = Snapping::Midpoint;
        opt.midline_width = 1.0;
    }
    return opt;
}

}  // namespace ffmip
