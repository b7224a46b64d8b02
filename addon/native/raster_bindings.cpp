// Python binding of the camera-view rasteriser (ffmip._native.rasterize).
// Argument checking with named errors lives in ffmip/blender/scene_footprints.py;
// this layer re-checks what memory safety depends on and releases the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <functional>
#include <stdexcept>

#include "raster.h"

namespace py = pybind11;

void run_without_gil(const std::function<void()>& work);  // bindings.cpp: stoppable by Ctrl-C

namespace ffmip {
namespace {

using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;
using I32 = py::array_t<int32_t, py::array::c_style | py::array::forcecast>;

Vec3 vec3(const F64& a, int row) {
    const double* p = a.data() + 3 * row;
    return {p[0], p[1], p[2]};
}

// rays: (6, 3) rows origin, origin_dx, origin_dy, dir, dir_dx, dir_dy;
// projection: (4, 4); positions (n, 3, 3); uvs (n, 3, 2); objects (n,).
py::tuple rasterize_py(int width, int height, const F64& rays, const F64& projection, double clip_start,
                       double clip_end, const F64& positions, const F64& uvs, const I32& objects, int threads) {
    if (width < 1 || height < 1 || width > 1 << 15 || height > 1 << 15)
        throw std::invalid_argument("render size must be 1..32768 pixels on a side");
    if (rays.ndim() != 2 || rays.shape(0) != 6 || rays.shape(1) != 3) throw std::invalid_argument("rays must be (6, 3)");
    if (projection.ndim() != 2 || projection.shape(0) != 4 || projection.shape(1) != 4)
        throw std::invalid_argument("projection must be (4, 4)");
    if (positions.ndim() != 3 || positions.shape(1) != 3 || positions.shape(2) != 3)
        throw std::invalid_argument("positions must be (n, 3, 3)");
    const int64_t n = positions.shape(0);
    if (uvs.ndim() != 3 || uvs.shape(0) != n || uvs.shape(1) != 3 || uvs.shape(2) != 2)
        throw std::invalid_argument("uvs must be (n, 3, 2)");
    if (objects.ndim() != 1 || objects.shape(0) != n) throw std::invalid_argument("objects must be (n,)");
    if (n > (int64_t{1} << 31) - 1) throw std::invalid_argument("too many triangles");
    if (!(clip_start > 0) || !(clip_end > clip_start)) throw std::invalid_argument("need 0 < clip_start < clip_end");

    RasterCamera cam;
    cam.width = width, cam.height = height;
    cam.origin = vec3(rays, 0), cam.origin_dx = vec3(rays, 1), cam.origin_dy = vec3(rays, 2);
    cam.dir = vec3(rays, 3), cam.dir_dx = vec3(rays, 4), cam.dir_dy = vec3(rays, 5);
    std::copy(projection.data(), projection.data() + 16, cam.projection);
    cam.clip_start = clip_start, cam.clip_end = clip_end;

    RasterTriangles tris;
    tris.positions = positions.data(), tris.uvs = uvs.data(), tris.object = objects.data(), tris.count = n;

    py::array_t<double> quads({static_cast<py::ssize_t>(height), static_cast<py::ssize_t>(width), py::ssize_t{4}, py::ssize_t{2}});
    py::array_t<uint8_t> mask({height, width});
    py::array_t<int32_t> object({height, width});
    py::array_t<int32_t> triangle({height, width});
    py::array_t<uint8_t> clipped({height, width});
    py::array_t<double> uv({height, width, 2});
    const RasterOutput out{quads.mutable_data(), mask.mutable_data(), object.mutable_data(), triangle.mutable_data(),
                           clipped.mutable_data(), uv.mutable_data()};
    run_without_gil([&] { rasterize(cam, tris, threads, out); });
    return py::make_tuple(quads, mask, object, triangle, clipped, uv);
}

}  // namespace
}  // namespace ffmip

void register_raster(py::module_& m) {
    m.def("rasterize", &ffmip::rasterize_py, py::arg("width"), py::arg("height"), py::arg("rays"),
          py::arg("projection"), py::arg("clip_start"), py::arg("clip_end"), py::arg("positions"), py::arg("uvs"),
          py::arg("objects"), py::arg("threads") = 0,
          "Nearest triangle per pixel centre and the pixel-corner UVs on its plane; returns "
          "(quads, mask, object, triangle, clipped, uv). See addon/native/raster.h.");
}
