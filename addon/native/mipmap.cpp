#include "mipmap.h"

#include <algorithm>
#include <stdexcept>

#include "parallel.h"

namespace ffmip {

namespace {

// Source texels and weights (summing to one) of one texel of the reduced axis.
struct Tap {
    int first = 0, count = 0;
    float weight[3] = {0.f, 0.f, 0.f};
};

// Exact box reduction of an axis of n texels to ceil(n/2): output texel k covers
// the source interval [k n/m, (k+1) n/m], at most three source texels.
std::vector<Tap> reduction_taps(int n, int m) {
    std::vector<Tap> taps(m);
    const double scale = static_cast<double>(n) / m;
    for (int k = 0; k < m; ++k) {
        const double lo = k * scale, hi = (k + 1) * scale;
        Tap& t = taps[k];
        t.first = static_cast<int>(lo);
        for (int s = t.first; s < n && s < hi && t.count < 3; ++s) {
            const double overlap = std::min<double>(s + 1, hi) - std::max<double>(s, lo);
            if (overlap > 0) t.weight[t.count++] = static_cast<float>(overlap / scale);
            else if (t.count == 0) ++t.first;
        }
    }
    return taps;
}

// Weighted sum of up to three texels, relative to the first so that equal
// inputs give exactly that input back.
Color4 reduce(const Color4* a, const Color4* b, const Color4* c, const Tap& t) {
    Color4 r = *a;
    if (t.count > 1) r.add_scaled(*b - *a, t.weight[1]);
    if (t.count > 2) r.add_scaled(*c - *a, t.weight[2]);
    return r;
}

// Fills dst (its size already set) from the level below it; check_interrupt()
// between rows.
void reduce_level(const Level& src, Level& dst) {
    // Reduce rows (u), then columns (v): the box is separable. A row of dst
    // needs at most three source rows reduced in u, done as it needs them, so
    // the build holds three rows of dst's width beyond the levels themselves.
    const std::vector<Tap> tu = reduction_taps(src.width, dst.width);
    const std::vector<Tap> tv = reduction_taps(src.height, dst.height);
    const size_t W = static_cast<size_t>(dst.width);
    std::vector<Color4> rows(3 * W);
    dst.texels.resize(W * dst.height);
    for (int j = 0; j < dst.height; ++j) {
        check_interrupt();
        const Tap& t = tv[j];
        for (int r = 0; r < std::max(1, t.count); ++r)
            for (int i = 0; i < dst.width; ++i) {
                const Tap& h = tu[i];
                const Color4* s = &src.at(h.first, t.first + r);
                rows[r * W + i] = reduce(s, h.count > 1 ? s + 1 : s, h.count > 2 ? s + 2 : s, h);
            }
        for (int i = 0; i < dst.width; ++i) {
            const Color4* s = &rows[i];
            dst.texels[j * W + i] = reduce(s, t.count > 1 ? s + W : s, t.count > 2 ? s + 2 * W : s, t);
        }
    }
}

}  // namespace

MipMap::MipMap(const float* texels, int height, int width, int channels, Wrap wrap_u, Wrap wrap_v)
    : channels_(channels), wrap_u_(wrap_u), wrap_v_(wrap_v),
      uv_limit_(double(1 << 28) / std::max(1, std::max(width, height))) {
    if (height < 1 || width < 1) throw std::invalid_argument("texels must be at least 1x1");
    if (channels < 1 || channels > 4) throw std::invalid_argument("texels must have 1 to 4 channels");

    Level base;
    base.width = width;
    base.height = height;
    base.texels.resize(static_cast<size_t>(width) * height);
    for (int j = 0; j < height; ++j) {
        check_interrupt();
        for (size_t k = static_cast<size_t>(j) * width, end = k + width; k < end; ++k)
            for (int c = 0; c < channels; ++c) base.texels[k].v[c] = texels[k * channels + c];
    }
    levels_.push_back(std::move(base));

    while (levels_.back().width > 1 || levels_.back().height > 1) {
        Level next;
        next.width = std::max(1, (levels_.back().width + 1) / 2);
        next.height = std::max(1, (levels_.back().height + 1) / 2);
        levels_.push_back(std::move(next));
    }
}

void MipMap::build_pyramid() const {
    if (pyramid_built_.load(std::memory_order_acquire)) return;
    std::lock_guard<BuildLock> lock(pyramid_lock_);
    if (pyramid_built_.load(std::memory_order_relaxed)) return;
    for (size_t l = 1; l < levels_.size(); ++l) reduce_level(levels_[l - 1], levels_[l]);
    pyramid_built_.store(true, std::memory_order_release);
}

namespace {
std::atomic<size_t> row_prefix_budget{RowPrefix::kDefaultBudget};
}  // namespace

size_t RowPrefix::set_budget(size_t bytes) { return row_prefix_budget.exchange(bytes); }
size_t RowPrefix::budget() { return row_prefix_budget.load(); }

RowPrefix::RowPrefix(const Level& level0, int channels) : level0_(level0), channels_(channels) {
    // Kept sums a row at a shift: columns 0, stride, 2 stride, ... <= width - 1, and width.
    auto per_row = [&](int shift) { return ((level0.width - 1) >> shift) + 2; };
    const size_t bytes_a_column_of_rows = static_cast<size_t>(level0.height) * channels * sizeof(double);
    const size_t limit = budget();
    shift_ = 0;
    while (shift_ < kMaxShift && per_row(shift_) * bytes_a_column_of_rows > limit) ++shift_;
    per_row_ = per_row(shift_);
    kept_.resize(static_cast<size_t>(level0.height) * per_row_ * channels);
    const int mask = stride() - 1;
    for (int j = 0; j < level0.height; ++j) {
        check_interrupt();
        double run[4] = {0, 0, 0, 0};
        double* kept = &kept_[static_cast<size_t>(j) * per_row_ * channels];
        for (int i = 0; i < level0.width; ++i) {
            if ((i & mask) == 0) kept = std::copy_n(run, channels, kept);
            const Color4& t = level0.at(i, j);
            for (int c = 0; c < channels; ++c) run[c] += t.v[c];
        }
        std::copy_n(run, channels, kept);  // the total
    }
}

const RowPrefix& MipMap::row_prefix() const {
    if (const RowPrefix* p = prefix_ready_.load(std::memory_order_acquire)) return *p;
    std::lock_guard<BuildLock> lock(prefix_lock_);
    if (!prefix_) {
        prefix_ = std::make_unique<RowPrefix>(levels_[0], channels_);
        prefix_ready_.store(prefix_.get(), std::memory_order_release);
    }
    return *prefix_;
}

}  // namespace ffmip
