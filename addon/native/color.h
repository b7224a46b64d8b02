// A texel value: up to four float channels, padded to four so every filter runs
// one code path whatever the texture's channel count.
#pragma once

namespace ffmip {

struct Color4 {
    float v[4] = {0.f, 0.f, 0.f, 0.f};

    Color4 operator+(const Color4& o) const {
        return {{v[0] + o.v[0], v[1] + o.v[1], v[2] + o.v[2], v[3] + o.v[3]}};
    }
    Color4 operator-(const Color4& o) const {
        return {{v[0] - o.v[0], v[1] - o.v[1], v[2] - o.v[2], v[3] - o.v[3]}};
    }
    Color4 operator*(float s) const { return {{v[0] * s, v[1] * s, v[2] * s, v[3] * s}}; }
    void add_scaled(const Color4& o, float s) {
        for (int c = 0; c < 4; ++c) v[c] += o.v[c] * s;
    }
};

// a + (b - a) t: exact when a == b, so constant textures stay exactly constant.
inline Color4 lerp(const Color4& a, const Color4& b, float t) { return a + (b - a) * t; }

// A weighted mean accumulated relative to an anchor texel.
//
// mean = anchor + sum w_i (t_i - anchor) / sum w_i. Where every t_i equals the
// anchor the differences are exactly zero, so a constant region returns exactly
// its value (a plain sum w_i t_i / sum w_i is off by rounding), and a large DC
// offset costs no precision.
class WeightedMean {
  public:
    explicit WeightedMean(const Color4& anchor) : anchor_(anchor) {}
    void add(const Color4& t, float w) {
        // The difference first, into a local: the sums' stores then cannot
        // alias the texel's loads, and the four channels go as one vector.
        const Color4 d = t - anchor_;
        for (int c = 0; c < 4; ++c) sum_[c] += w * d.v[c];
        weight_ += w;
    }
    float weight() const { return weight_; }
    // Undefined for a zero total weight; callers guard that case first.
    Color4 mean() const {
        Color4 r = anchor_;
        const float inv = 1.0f / weight_;
        for (int c = 0; c < 4; ++c) r.v[c] += sum_[c] * inv;
        return r;
    }

  private:
    Color4 anchor_;
    float sum_[4] = {0.f, 0.f, 0.f, 0.f};
    float weight_ = 0.f;
};

}  // namespace ffmip
