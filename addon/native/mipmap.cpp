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

    // Reduce rows (u), then columns (v): the box is separable.
    const std::vector<Tap> tu = reduction_taps(src.width, dst.width);
    std::vector<Color4> rows(static_cast<size_t>(dst.width) * src.height);
    for (int j = 0; j < src.height; ++j) {
        check_interrupt();
        for (int i = 0; i < dst.width; ++i) {
            const Tap& t = tu[i];
            const Color4* s = &src.at(t.first, j);
            rows[static_cast<size_t>(j) * dst.width + i] =
                reduce(s, t.count > 1 ? s + 1 : s, t.count > 2 ? s + 2 : s, t);
        }
    }

    const std::vector<Tap> tv = reduction_taps(src.height, dst.height);
    dst.texels.resize(static_cast<size_t>(dst.width) * dst.height);
    for (int j = 0; j < dst.height; ++j) {
        check_interrupt();
        const Tap& t = tv[j];
        for (int i = 0; i < dst.width; ++i) {
            const Color4* s = &rows[static_cast<size_t>(t.first) * dst.width + i];
            dst.texels[static_cast<size_t>(j) * dst.width + i] =
                reduce(s, t.count > 1 ? s + dst.width : s, t.count > 2 ? s + 2 * dst.width : s, t);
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
    std::lock_guard<std::mutex> lock(pyramid_mutex_);
    if (pyramid_built_.load(std::memory_order_relaxed)) return;
    for (size_t l = 1; l < levels_.size(); ++l) reduce_level(levels_[l - 1], levels_[l]);
    pyramid_built_.store(true, std::memory_order_release);
}

const RowPrefix& MipMap::row_prefix() const {
    if (const RowPrefix* p = prefix_ready_.load(std::memory_order_acquire)) return *p;
    std::lock_guard<std::mutex> lock(prefix_mutex_);
    if (!prefix_) {
        const Level& l0 = levels_[0];
        auto p = std::make_unique<RowPrefix>();
        p->width = l0.width;
        p->height = l0.height;
        p->channels = channels_;
        p->sums.assign(static_cast<size_t>(l0.height) * (l0.width + 1) * channels_, 0.0);
        for (int j = 0; j < l0.height; ++j) {
            check_interrupt();
            for (int i = 0; i < l0.width; ++i) {
                const double* prev = p->at(i, j);
                double* next = const_cast<double*>(p->at(i + 1, j));
                for (int c = 0; c < channels_; ++c) next[c] = prev[c] + l0.at(i, j).v[c];
            }
        }
        prefix_ = std::move(p);
        prefix_ready_.store(prefix_.get(), std::memory_order_release);
    }
    return *prefix_;
}

}  // namespace ffmip
