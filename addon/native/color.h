// A texel value: up to four float channels, padded to four so every filter runs
// one code path whatever the texture's channel count.
#pragma once

namespace ffmip {

#if defined(__GNUC__) || defined(__clang__)
// The four channels as one vector (GCC and Clang vector extensions): lane-wise
// arithmetic is one SSE/NEON instruction, and a Color4 returned from a call
// comes back in one register. As a plain array the SysV ABI returns it in two,
// which the caller stored and read back as one 16-byte load: a failed store
// forwarding on every bilinear lookup that was not inlined.
typedef float Lanes4 __attribute__((vector_size(16)));
#else
// Other compilers: the same lane-wise operations on an array.
struct Lanes4 {
    float x[4];
    float& operator[](int c) { return x[c]; }
    float operator[](int c) const { return x[c]; }
    Lanes4 operator+(const Lanes4& o) const { return {{x[0] + o.x[0], x[1] + o.x[1], x[2] + o.x[2], x[3] + o.x[3]}}; }
    Lanes4 operator-(const Lanes4& o) const { return {{x[0] - o.x[0], x[1] - o.x[1], x[2] - o.x[2], x[3] - o.x[3]}}; }
    Lanes4 operator*(float s) const { return {{x[0] * s, x[1] * s, x[2] * s, x[3] * s}}; }
};
#endif

struct Color4 {
    Lanes4 v = {0.f, 0.f, 0.f, 0.f};

    Color4 operator+(const Color4& o) const { return {v + o.v}; }
    Color4 operator-(const Color4& o) const { return {v - o.v}; }
    Color4 operator*(float s) const { return {v * s}; }
    void add_scaled(const Color4& o, float s) { v = v + o.v * s; }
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
        sum_ = sum_ + (t.v - anchor_.v) * w;
        weight_ += w;
    }
    float weight() const { return weight_; }
    // Undefined for a zero total weight; callers guard that case first.
    Color4 mean() const { return {anchor_.v + sum_ * (1.0f / weight_)}; }

  private:
    Color4 anchor_;
    Lanes4 sum_ = {0.f, 0.f, 0.f, 0.f};
    float weight_ = 0.f;
};

}  // namespace ffmip
