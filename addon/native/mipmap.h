// The MIPmap pyramid: level 0 is the texture, each next level halves both axes
// (an axis of one texel stays one texel) down to 1x1. Every level's size is
// known from the start; the texels of levels 1 and up are computed only when a
// mode that reads them first runs (build_pyramid), so nearest, bilinear,
// reference and supersample never pay for them.
//
// Odd sizes: level l+1 has ceil(n/2) texels on an axis of n, and its texel k
// covers the same UV interval [k/n', (k+1)/n'] as every texel grid does; its
// value is the exact area mean of the level-l texels (constant squares) over
// that interval. So a 3-texel axis reduces with weights (1, 1/2)/1.5 and
// (1/2, 1)/1.5, the mean of the texture is kept exactly at every level, and a
// level-l texel still spans W0/Wl level-0 texels (2^l for power-of-two sizes).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "build_lock.h"
#include "check.h"
#include "color.h"
#include "huge_pages.h"

namespace ffmip {

// What a texel index outside the texture reads, per axis.
enum class Wrap : uint8_t {
    Repeat,  // the texture tiles the plane (period n texels)
    Clamp,   // the edge texel continues
    Black,   // zero in every channel
    Mirror,  // the texture and its mirror image alternate (period 2 n), as
             // Blender's Image Texture MIRROR extension
};

// i mod p in [0, p) for an i outside [0, p) (p > 0). Indices beside a texture
// mostly lie within one period of it (footprints are shifted to the first
// period), and those take no division.
inline int wrap_period(int i, int p) {
    const int k = i < 0 ? i + p : i - p;  // no overflow: p is added to a negative i only
    if (static_cast<unsigned>(k) < static_cast<unsigned>(p)) return k;
    const int r = i % p;
    return r < 0 ? r + p : r;
}

// One axis's wrap rule applied to a texel index. Returns false where the texel
// lies outside the texture under Black (it then reads as zero in every channel).
inline bool wrap_index(int& i, int n, Wrap wrap) {
    if (static_cast<unsigned>(i) < static_cast<unsigned>(n)) return true;
    // Tested in this order, the commonest first (a switch tests Repeat last).
    if (wrap == Wrap::Repeat) {
        i = wrap_period(i, n);
        return true;
    }
    if (wrap == Wrap::Clamp) {
        i = i < 0 ? 0 : n - 1;
        return true;
    }
    if (wrap == Wrap::Black) return false;
    const int period = 2 * n;  // Mirror
    if (static_cast<unsigned>(i) >= static_cast<unsigned>(period)) i = wrap_period(i, period);
    if (i >= n) i = period - 1 - i;
    return true;
}

struct Level {
    int width = 0, height = 0;
    std::vector<Color4, HugePageAllocator<Color4>> texels;  // row-major, row 0 at v = 0

    const Color4& at(int i, int j) const {
        FFMIP_DCHECK(i >= 0 && i < width && j >= 0 && j < height);
        FFMIP_DCHECK(texels.size() == static_cast<size_t>(width) * height);  // the pyramid is built
        return texels[static_cast<size_t>(j) * width + i];
    }
    // Whether the w x h texels whose lower-left is (i, j) all lie inside.
    bool holds(int i, int j, int w, int h) const { return i >= 0 && j >= 0 && i + w <= width && j + h <= height; }
};

// Per-row running sums of level 0 in double precision, for the exact reference:
// R_j(i) = the sum of texels (m, j) for m < i, per channel, added in order of
// m. Kept at every column where that takes at most budget() bytes (by default
// every texture up to 2048 x 2048 RGBA, the largest the bakes use); beyond, at
// every stride()-th column, the smallest power of two up to 2^kMaxShift whose
// sums fit the budget (C/2 bytes per texel at 16, whatever the budget), and at
// each row's end. extend() adds the at most stride() - 1 texels after a kept
// column in the same order, so it gives the bits a sum kept at every column
// would. (Every column's sums spare those additions, which the walk makes at
// each change of row, nearly every step on thin footprints.)
class RowPrefix {
  public:
    // 2048 x 2048 RGBA's sums at every column take 8 bytes a channel a texel
    // (twice level 0) and its row ends a little more: 128.06 MiB, with room.
    static constexpr size_t kDefaultBudget = size_t{160} << 20;
    static constexpr int kMaxShift = 4;  // log2 of the most columns between kept sums

    // The budget of the sums built from now on, in bytes (sums already built
    // keep their stride); returns the one before. Thread-safe.
    static size_t set_budget(size_t bytes);
    static size_t budget();

    // Sums level0's rows (channels 1..4), stopping with Interrupted
    // (parallel.h) between rows where the work must stop.
    RowPrefix(const Level& level0, int channels);

    int width() const { return level0_.width; }
    int height() const { return level0_.height; }
    // Columns from one kept sum to the next: a power of two up to 2^kMaxShift.
    int stride() const { return 1 << shift_; }

    // The kept column at or before column i (i >= 0).
    int kept_column(int i) const { return i >> shift_ << shift_; }
    // R_j(kept_column(i)) for i in [0, width), channels values.
    const double* kept(int i, int j) const {
        FFMIP_DCHECK(i >= 0 && i < width() && j >= 0 && j < height());
        return &kept_[(static_cast<size_t>(j) * per_row_ + (i >> shift_)) * channels_];
    }
    // The running sums after column m of row j: given part[from] = R_j(m +
    // from), sets part[k] = R_j(m + k) for k in (from, to] (m + to <= width),
    // each part[k - 1] plus texel (m + k - 1, j): the chain of additions, in
    // order of column, that the kept sums come from, so from a kept sum each is
    // the sum kept at every column would hold, to the bit. S holds a sum's
    // channels (in lanes), and widen(texel) gives a texel as an S. Always
    // inlined: this header is compiled for the baseline, and an out-of-line
    // copy could not inline a kernel's widen.
    template <class S, class Widen>
#if defined(__GNUC__) || defined(__clang__)
    __attribute__((always_inline))
#endif
    void extend(int m, int j, int from, int to, S* part, Widen&& widen) const {
        FFMIP_DCHECK(m >= 0 && m + to <= width() && j >= 0 && j < height());
        for (int k = from; k < to; ++k) part[k + 1] = part[k] + widen(level0_.at(m + k, j));
    }
    // R_j(i) in place, for i in [0, width], where stride() is 1: row j's sums
    // lie row_pitch() * j doubles after row 0's, column i's i * channels
    // doubles after column 0's.
    const double* at(int i, int j) const {
        FFMIP_DCHECK(shift_ == 0 && i >= 0 && i <= width() && j >= 0 && j < height());
        return &kept_[static_cast<size_t>(j) * row_pitch() + static_cast<size_t>(i) * channels_];
    }
    size_t row_pitch() const { return static_cast<size_t>(per_row_) * channels_; }
    // R_j(width): the row's total, channels_ values.
    const double* total(int j) const { return &kept_[(static_cast<size_t>(j) * per_row_ + per_row_ - 1) * channels_]; }

  private:
    const Level& level0_;
    int channels_;
    int shift_;    // log2(stride())
    int per_row_;  // kept sums a row: columns 0, stride(), 2 stride(), ... <= width - 1, and width
    std::vector<double> kept_;  // [row][kept column][channel]
};

class MipMap {
  public:
    // texels: height x width x channels float32, row 0 at v = 0, channels 1..4.
    // Stops with Interrupted (parallel.h) between rows of the copy.
    MipMap(const float* texels, int height, int width, int channels, Wrap wrap_u, Wrap wrap_v);
    MipMap(const MipMap&) = delete;
    MipMap& operator=(const MipMap&) = delete;

    int levels() const { return static_cast<int>(levels_.size()); }
    int channels() const { return channels_; }
    // Level l; its texels exist for l > 0 only after build_pyramid() (width and
    // height always do).
    const Level& level(int l) const {
        FFMIP_DCHECK(l >= 0 && l < levels());
        return levels_[l];
    }

    // Computes levels 1 and up, once; thread-safe. Call before any filter that
    // reads them starts its threads. Stops with Interrupted between rows where
    // the work must stop; the next call starts again.
    void build_pyramid() const;
    bool pyramid_built() const { return pyramid_built_.load(); }
    Wrap wrap_u() const { return wrap_u_; }
    Wrap wrap_v() const { return wrap_v_; }
    // Largest |u| or |v| a footprint corner may have: 2^28 level-0 texels from
    // the origin, well inside int's range for texel indices at any level.
    double uv_limit() const { return uv_limit_; }

    // Texel (i, j) of level l with the wrap rules applied.
    Color4 texel(int l, int i, int j) const {
        const Level& lv = level(l);
        if (!wrap_index(i, lv.width, wrap_u_) || !wrap_index(j, lv.height, wrap_v_)) return {};
        return lv.at(i, j);
    }

    // Built on first use, thread-safe; a build stopped by Interrupted is
    // started again by the next call.
    const RowPrefix& row_prefix() const;

  private:
    mutable std::vector<Level> levels_;  // sizes set at construction, texels of l > 0 by build_pyramid
    int channels_;
    Wrap wrap_u_, wrap_v_;
    double uv_limit_;
    // Locks, not std::once_flag: a build may stop with Interrupted, and a
    // call_once left by an exception hangs the next call on some libstdc++
    // targets (GCC bug 66146); BuildLock, not std::mutex: a child process
    // forked during a build must be able to build again.
    mutable BuildLock pyramid_lock_, prefix_lock_;
    mutable std::atomic<bool> pyramid_built_{false};
    mutable std::unique_ptr<RowPrefix> prefix_;
    mutable std::atomic<const RowPrefix*> prefix_ready_{nullptr};
};

}  // namespace ffmip
