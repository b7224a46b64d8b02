// Camera-view rasteriser (see raster.h). Three steps:
//   1. Triangle setup: drop degenerate and fully clipped triangles, clip the
//      rest against the near plane only to bound their pixels, and bin them by
//      bands of rows.
//   2. Visibility: per band, exact ray-triangle tests at the pixel centres
//      inside each triangle's pixel bounds, keeping the nearest hit.
//   3. Footprints: per visible pixel, the four corner rays against the hit
//      triangle's plane, UV from the barycentric coordinates of the points.
#include "raster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "parallel.h"

namespace ffmip {
namespace {

constexpr int kBandRows = 8;
// Barycentric slack of the centre test, so that a ray through a shared edge
// hits at least one of the two triangles despite rounding.
constexpr double kEdgeSlack = 1e-10;

struct Setup {
    Vec3 v0, e1, e2, normal;
    double d00, d01, d11, inv_den;  // Gram matrix of (e1, e2) and 1 / its determinant
    double uv0[2], du1[2], du2[2];
    int x0, x1, y0, y1;  // pixel bounds, inclusive
    int32_t object;
};

Vec3 ray_origin(const RasterCamera& c, double x, double y) { return c.origin + c.origin_dx * x + c.origin_dy * y; }
Vec3 ray_dir(const RasterCamera& c, double x, double y) { return c.dir + c.dir_dx * x + c.dir_dy * y; }

// Pixel coordinates of a camera-space point in front of the near plane.
bool project(const RasterCamera& c, Vec3 p, double& px, double& py) {
    const double* m = c.projection;
    const double cx = m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3];
    const double cy = m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7];
    const double cw = m[12] * p.x + m[13] * p.y + m[14] * p.z + m[15];
    if (!(cw > 0)) return false;
    px = (cx / cw + 1.0) * 0.5 * c.width;
    py = (cy / cw + 1.0) * 0.5 * c.height;
    return std::isfinite(px) && std::isfinite(py);
}

// Triangle setup; false if the triangle cannot be seen.
bool setup_triangle(const RasterCamera& cam, const double* p, const double* uv, int32_t object, Setup& s) {
    const Vec3 v[3] = {{p[0], p[1], p[2]}, {p[3], p[4], p[5]}, {p[6], p[7], p[8]}};
    for (int k = 0; k < 9; ++k)
        if (!std::isfinite(p[k])) return false;
    for (int k = 0; k < 6; ++k)
        if (!std::isfinite(uv[k])) return false;
    s.v0 = v[0], s.e1 = v[1] - v[0], s.e2 = v[2] - v[0];
    s.normal = cross(s.e1, s.e2);
    s.d00 = dot(s.e1, s.e1), s.d01 = dot(s.e1, s.e2), s.d11 = dot(s.e2, s.e2);
    const double den = s.d00 * s.d11 - s.d01 * s.d01;
    if (!(den > 0) || dot(s.normal, s.normal) == 0) return false;  // degenerate
    s.inv_den = 1.0 / den;
    for (int k = 0; k < 2; ++k) s.uv0[k] = uv[k], s.du1[k] = uv[2 + k] - uv[k], s.du2[k] = uv[4 + k] - uv[k];
    s.object = object;

    // Clip the triangle to z <= -clip_start (Sutherland-Hodgman, one plane),
    // then bound the projected polygon. Past the far plane: nothing to see.
    const double zn = -cam.clip_start, zf = -cam.clip_end;
    if (v[0].z < zf && v[1].z < zf && v[2].z < zf) return false;
    Vec3 poly[4];
    int n = 0;
    for (int k = 0; k < 3; ++k) {
        const Vec3 a = v[k], b = v[(k + 1) % 3];
        const bool ain = a.z <= zn, bin = b.z <= zn;
        if (ain) poly[n++] = a;
        if (ain != bin) poly[n++] = a + (b - a) * ((zn - a.z) / (b.z - a.z));
    }
    if (n == 0) return false;
    double xmin = std::numeric_limits<double>::infinity(), ymin = xmin, xmax = -xmin, ymax = -xmin;
    for (int k = 0; k < n; ++k) {
        double px, py;
        if (!project(cam, poly[k], px, py)) return false;
        xmin = std::min(xmin, px), xmax = std::max(xmax, px);
        ymin = std::min(ymin, py), ymax = std::max(ymax, py);
    }
    // Centres (i + 0.5) within the bounds, one pixel of margin for rounding.
    const double big = 1e9;
    s.x0 = static_cast<int>(std::max(0.0, std::floor(std::max(-big, xmin) - 0.5) - 1));
    s.x1 = static_cast<int>(std::min(cam.width - 1.0, std::ceil(std::min(big, xmax) - 0.5) + 1));
    s.y0 = static_cast<int>(std::max(0.0, std::floor(std::max(-big, ymin) - 0.5) - 1));
    s.y1 = static_cast<int>(std::min(cam.height - 1.0, std::ceil(std::min(big, ymax) - 0.5) + 1));
    return s.x0 <= s.x1 && s.y0 <= s.y1;
}

// Exact two-sided ray-triangle test (Moeller-Trumbore); t in [0, 1].
bool hit_triangle(const Setup& s, Vec3 o, Vec3 d, double& t) {
    const Vec3 pvec = cross(d, s.e2);
    const double det = dot(s.e1, pvec);
    if (det == 0 || !std::isfinite(det)) return false;  // ray in the triangle's plane: edge-on
    const double inv = 1.0 / det;
    const Vec3 tvec = o - s.v0;
    const double u = dot(tvec, pvec) * inv;
    if (u < -kEdgeSlack || u > 1 + kEdgeSlack) return false;
    const Vec3 qvec = cross(tvec, s.e1);
    const double v = dot(d, qvec) * inv;
    if (v < -kEdgeSlack || u + v > 1 + kEdgeSlack) return false;
    t = dot(s.e2, qvec) * inv;
    return t >= 0 && t <= 1;
}

// The ray's parameter where it meets the triangle's plane inside [near, far].
bool hit_plane(const Setup& s, Vec3 o, Vec3 d, double& t) {
    const double den = dot(s.normal, d);
    if (den == 0) return false;
    t = dot(s.normal, s.v0 - o) / den;
    return t > 0 && t <= 1 && std::isfinite(t);
}

void plane_uv(const Setup& s, Vec3 p, double* uv) {
    const Vec3 q = p - s.v0;
    const double d20 = dot(q, s.e1), d21 = dot(q, s.e2);
    const double b1 = (s.d11 * d20 - s.d01 * d21) * s.inv_den;
    const double b2 = (s.d00 * d21 - s.d01 * d20) * s.inv_den;
    uv[0] = s.uv0[0] + b1 * s.du1[0] + b2 * s.du2[0];
    uv[1] = s.uv0[1] + b1 * s.du1[1] + b2 * s.du2[1];
}

// UV of pixel corner (x, y) on the triangle's plane; (cx, cy) is the centre,
// whose ray meets the plane. Returns true if the corner had to be pulled in.
bool corner_uv(const RasterCamera& cam, const Setup& s, double x, double y, double cx, double cy, double* uv) {
    double t;
    Vec3 o = ray_origin(cam, x, y), d = ray_dir(cam, x, y);
    if (hit_plane(s, o, d, t)) {
        plane_uv(s, o + d * t, uv);
        return false;
    }
    // Largest fraction f of the way from the centre to the corner whose ray
    // still meets the plane within [near, far]; that set is an interval
    // starting at the centre, as the plane's visible part is convex.
    double lo = 0.0, hi = 1.0, tlo = -1;
    for (int it = 0; it < 60; ++it) {
        const double f = 0.5 * (lo + hi);
        const double fx = cx + (x - cx) * f, fy = cy + (y - cy) * f;
        if (hit_plane(s, ray_origin(cam, fx, fy), ray_dir(cam, fx, fy), t))
            lo = f, tlo = t;
        else
            hi = f;
    }
    const double fx = cx + (x - cx) * lo, fy = cy + (y - cy) * lo;
    o = ray_origin(cam, fx, fy), d = ray_dir(cam, fx, fy);
    if (tlo < 0 && !hit_plane(s, o, d, tlo)) tlo = 0;  // only the centre itself: a point footprint
    plane_uv(s, o + d * tlo, uv);
    return true;
}

}  // namespace

void rasterize(const RasterCamera& cam, const RasterTriangles& tris, int threads, const RasterOutput& out) {
    const int W = cam.width, H = cam.height;
    const int64_t npix = static_cast<int64_t>(W) * H;
    std::fill(out.quads, out.quads + npix * 8, 0.0);
    std::fill(out.mask, out.mask + npix, uint8_t{0});
    std::fill(out.object, out.object + npix, int32_t{-1});
    std::fill(out.triangle, out.triangle + npix, int32_t{-1});
    std::fill(out.clipped, out.clipped + npix, uint8_t{0});
    std::fill(out.uv, out.uv + npix * 2, 0.0);
    if (W <= 0 || H <= 0 || tris.count == 0) return;

    // 1. Setup, in parallel; then bins of triangle indices per band of rows,
    // in triangle order.
    std::vector<Setup> setup(tris.count);
    std::vector<uint8_t> live(tris.count, 0);
    const int64_t setup_chunk = 4096;
    parallel_for(tris.count, setup_chunk, threads, [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i)
            live[i] = setup_triangle(cam, tris.positions + 9 * i, tris.uvs + 6 * i, tris.object[i], setup[i]);
    });
    const int bands = (H + kBandRows - 1) / kBandRows;
    std::vector<std::vector<int32_t>> bins(bands);
    for (int64_t i = 0; i < tris.count; ++i) {
        if (!live[i]) continue;
        for (int b = setup[i].y0 / kBandRows; b <= setup[i].y1 / kBandRows; ++b) bins[b].push_back(static_cast<int32_t>(i));
    }

    // 2 and 3, per band.
    parallel_for(bands, 1, threads, [&](int64_t b, int64_t) {
        const int r0 = static_cast<int>(b) * kBandRows, r1 = std::min(H, r0 + kBandRows);
        std::vector<double> depth(static_cast<size_t>(r1 - r0) * W, std::numeric_limits<double>::infinity());
        std::vector<int32_t> best(static_cast<size_t>(r1 - r0) * W, -1);
        for (const int32_t i : bins[b]) {
            const Setup& s = setup[i];
            const int y0 = std::max(r0, s.y0), y1 = std::min(r1 - 1, s.y1);
            for (int y = y0; y <= y1; ++y)
                for (int x = s.x0; x <= s.x1; ++x) {
                    const double cx = x + 0.5, cy = y + 0.5;
                    double t;
                    if (!hit_triangle(s, ray_origin(cam, cx, cy), ray_dir(cam, cx, cy), t)) continue;
                    const size_t k = static_cast<size_t>(y - r0) * W + x;
                    if (t < depth[k]) depth[k] = t, best[k] = i;  // ascending i: ties keep the lowest
                }
        }
        for (int y = r0; y < r1; ++y)
            for (int x = 0; x < W; ++x) {
                const int32_t i = best[static_cast<size_t>(y - r0) * W + x];
                if (i < 0) continue;
                const Setup& s = setup[i];
                const int64_t p = static_cast<int64_t>(y) * W + x;
                const double cx = x + 0.5, cy = y + 0.5;
                const double corner[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
                bool clipped = false;
                for (int c = 0; c < 4; ++c)
                    clipped |= corner_uv(cam, s, x + corner[c][0], y + corner[c][1], cx, cy, out.quads + p * 8 + 2 * c);
                double t;
                const Vec3 o = ray_origin(cam, cx, cy), d = ray_dir(cam, cx, cy);
                if (!hit_plane(s, o, d, t)) t = 0;  // cannot happen for a hit triangle but for rounding at t = 0
                plane_uv(s, o + d * t, out.uv + p * 2);
                out.mask[p] = 1;
                out.object[p] = s.object;
                out.triangle[p] = i;
                out.clipped[p] = clipped;
            }
    });
}

}  // namespace ffmip
