// Camera-view rasteriser: which triangle each pixel's centre sees, and the
// UV footprint of the pixel on that triangle's plane.
//
// Units: camera space (Blender's: x right, y up, looking down -z). Pixel
// coordinates (x, y) have x in [0, width] left to right and y in [0, height]
// bottom to top, so pixel (i, j) is the square [i, i+1] x [j, j+1], its
// centre (i + 0.5, j + 0.5), and row 0 is the bottom row (Blender's order).
//
// Rays: the ray of pixel point (x, y) is P(t) = O(x, y) + t D(x, y) with O and
// D affine in (x, y). The caller builds them from the camera's projection:
// O is the point on the near clip plane and O + D the point on the far clip
// plane, so t in [0, 1] is the visible depth range for perspective and
// orthographic cameras alike.
#pragma once

#include <cstdint>

namespace ffmip {

struct Vec3 {
    double x = 0.0, y = 0.0, z = 0.0;

    Vec3() = default;
    constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}
    Vec3 operator+(Vec3 o) const { return {x + o.x, y + o.y, z + o.z}; }
    Vec3 operator-(Vec3 o) const { return {x - o.x, y - o.y, z - o.z}; }
    Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
};

inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }

struct RasterCamera {
    int width = 0, height = 0;  // render size in pixels (after resolution percentage)
    // Ray origin O(x, y) = origin + x * origin_dx + y * origin_dy (on the near plane).
    Vec3 origin, origin_dx, origin_dy;
    // Ray direction D(x, y) = dir + x * dir_dx + y * dir_dy (near plane to far plane).
    Vec3 dir, dir_dx, dir_dy;
    // Camera space to clip space, row-major 4x4; used only to bound each
    // triangle's pixels (coverage itself is decided by exact ray tests).
    double projection[16] = {};
    double clip_start = 0.1, clip_end = 100.0;  // near and far distances along -z
};

// One triangle in camera space with its per-corner UVs.
struct RasterTriangles {
    const double* positions = nullptr;  // n x 3 corners x (x, y, z)
    const double* uvs = nullptr;        // n x 3 corners x (u, v)
    const int32_t* object = nullptr;    // n: object index of each triangle
    int64_t count = 0;
};

struct RasterOutput {
    double* quads = nullptr;      // height x width x 4 x 2, corners (x0,y0) (x1,y0) (x1,y1) (x0,y1); 0 where unmasked
    uint8_t* mask = nullptr;      // height x width: 1 where the centre ray hits a triangle in [near, far]
    int32_t* object = nullptr;    // height x width: the hit triangle's object, -1 where unmasked
    int32_t* triangle = nullptr;  // height x width: the hit triangle's index, -1 where unmasked
    uint8_t* clipped = nullptr;   // height x width: 1 where a corner ray missed the plane inside [near, far]
    double* uv = nullptr;         // height x width x 2: UV at the pixel centre; 0 where unmasked
};

// Rasterises the triangles. Nearest hit per pixel centre (ties: lowest
// triangle index, so the result does not depend on thread count); both faces
// count. Each pixel corner ray is intersected with the hit triangle's plane
// (extended past its edges) and the UV interpolated from the 3-D barycentric
// coordinates of that point, which is perspective-correct and exact for
// planar triangles. A corner ray that meets the plane behind the near plane,
// past the far plane, or not at all is moved toward the centre ray to the
// last point that still meets it within [near, far] (marked in `clipped`).
// threads: 0 = all hardware threads. Runs without touching Python.
void rasterize(const RasterCamera& cam, const RasterTriangles& tris, int threads, const RasterOutput& out);

}  // namespace ffmip
