// Python bindings (module ffmip._native). Argument checking with named errors
// lives in the Python layer (ffmip/api.py); this layer converts arrays, releases
// the GIL around the work, and re-checks what memory safety depends on.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>

#include "filter.h"
#include "mipmap.h"
#include "parallel.h"
#include "tables.h"

namespace py = pybind11;
using namespace ffmip;
void register_raster(py::module_& m);  // raster_bindings.cpp

namespace {

using F32 = py::array_t<float, py::array::c_style | py::array::forcecast>;
using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::shared_ptr<MipMap> make_mipmap(const F32& texels, Wrap wrap_u, Wrap wrap_v) {
    if (texels.ndim() != 3) throw std::invalid_argument("texels must have shape (H, W, C)");
    const auto H = texels.shape(0), W = texels.shape(1), C = texels.shape(2);
    const float* data = texels.data();
    py::gil_scoped_release release;
    return std::make_shared<MipMap>(data, static_cast<int>(H), static_cast<int>(W), static_cast<int>(C), wrap_u, wrap_v);
}

py::array_t<float> level_array(const MipMap& mip, int l) {
    if (l < 0 || l >= mip.levels()) throw py::index_error("level out of range");
    if (l > 0) {
        py::gil_scoped_release release;
        mip.build_pyramid();
    }
    const Level& lv = mip.level(l);
    const int C = mip.channels();
    py::array_t<float> out({lv.height, lv.width, C});
    float* o = out.mutable_data();
    for (size_t k = 0; k < lv.texels.size(); ++k)
        for (int c = 0; c < C; ++c) o[k * C + c] = lv.texels[k].v[c];
    return out;
}

int64_t check_quads(const F64& quads) {
    if (quads.ndim() != 3 || quads.shape(1) != 4 || quads.shape(2) != 2)
        throw std::invalid_argument("quads must have shape (N, 4, 2)");
    return quads.shape(0);
}

py::tuple filter(const MipMap& mip, const F64& quads, const FilterOptions& opt) {
    const int64_t n = check_quads(quads);
    if (!valid_M(opt.M)) throw std::invalid_argument("M must be 8, 16, 32 or 64");
    if (opt.supersample < 1 || opt.fa_max_probes < 1 || !(opt.ewa_max_anisotropy >= 1))
        throw std::invalid_argument("supersample and fa_max_probes must be >= 1, ewa_max_anisotropy >= 1");
    py::array_t<float> colors({n, static_cast<int64_t>(mip.channels())});
    py::array_t<float> level(n);
    py::array_t<int32_t> texels(n);
    py::array_t<uint8_t> path(n);
    const FilterOutput out{colors.mutable_data(), level.mutable_data(), texels.mutable_data(), path.mutable_data()};
    const double* q = quads.data();
    {
        py::gil_scoped_release release;
        filter_batch(mip, q, n, opt, out);
    }
    return py::make_tuple(colors, level, texels, path);
}

py::array_t<uint8_t> paper_premise(const MipMap& mip, const F64& quads, int M, Snapping snapping, int threads) {
    const int64_t n = check_quads(quads);
    if (!valid_M(M)) throw std::invalid_argument("M must be 8, 16, 32 or 64");
    py::array_t<uint8_t> result(n);
    uint8_t* r = result.mutable_data();
    const double* q = quads.data();
    {
        py::gil_scoped_release release;
        paper_premise_batch(mip, q, n, M, snapping, threads, r);
    }
    return result;
}

TableSpec spec_of(int M, Snapping snapping, int a, int b) {
    if (!valid_M(M) || a < 2 || b < 2 || a * b != M) throw std::invalid_argument("no such table shape");
    TableSpec s;
    s.M = M, s.snapping = snapping, s.a = a, s.b = b;
    return s;
}

py::array table_weights(int M, Snapping snapping, int a, int b, bool bytes, bool cached) {
    const TableSpec spec = spec_of(M, snapping, a, b);
    std::unique_ptr<WeightTable> fresh;
    const WeightTable* t;
    if (cached) {
        py::gil_scoped_release release;
        t = &TableCache::instance().get(spec);
    } else {
        py::gil_scoped_release release;
        fresh = std::make_unique<WeightTable>(build_table(spec));
        t = fresh.get();
    }
    const std::vector<int64_t> shape{t->triangles, M};
    if (bytes) {
        py::array_t<uint8_t> out(shape);
        std::copy(t->byte_weights.begin(), t->byte_weights.end(), out.mutable_data());
        return out;
    }
    py::array_t<float> out(shape);
    std::copy(t->weights.begin(), t->weights.end(), out.mutable_data());
    return out;
}

py::dict paper_structure(int M, Snapping snapping, int a, int b) {
    const TableSpec spec = spec_of(M, snapping, a, b);
    size_t stage[3], w, pointers;
    {
        py::gil_scoped_release release;
        const WeightTable t = build_table(spec);
        const PaperStructure ps = build_paper_structure(t);
        stage[0] = ps.stage1.size(), stage[1] = ps.stage2.size(), stage[2] = ps.stage3.size();
        w = ps.W.size();
        pointers = ps.pointers();
    }
    py::dict d;
    d["weights"] = w;
    d["pointers"] = pointers;
    d["stage_pointers"] = py::make_tuple(stage[0], stage[1], stage[2]);
    return d;
}

}  // namespace

PYBIND11_MODULE(_native, m) {
    m.doc() = "ffmip native core: MIPmaps, FFM weighting tables and every filter mode";
    register_raster(m);

    py::enum_<Wrap>(m, "Wrap").value("repeat", Wrap::Repeat).value("clamp", Wrap::Clamp).value("black", Wrap::Black);
    py::enum_<Snapping>(m, "Snapping").value("midpoint", Snapping::Midpoint).value("integer", Snapping::Integer);
    py::enum_<Collapsed>(m, "Collapsed").value("midline", Collapsed::Midline).value("box", Collapsed::Box);
    py::enum_<ExactWindow>(m, "ExactWindow").value("eq11", ExactWindow::Eq11).value("fit", ExactWindow::Fit);
    py::enum_<Mode>(m, "Mode")
        .value("nearest", Mode::Nearest)
        .value("bilinear", Mode::Bilinear)
        .value("trilinear", Mode::Trilinear)
        .value("footprint_assembly", Mode::FootprintAssembly)
        .value("ffm", Mode::FFM)
        .value("ffm_adaptive", Mode::FFMAdaptive)
        .value("ffm_exact", Mode::FFMExact)
        .value("ewa", Mode::EWA)
        .value("reference", Mode::Reference)
        .value("supersample", Mode::Supersample);
    py::enum_<Path>(m, "Path")
        .value("NEAREST", Path::Nearest)
        .value("BILINEAR", Path::Bilinear)
        .value("TRILINEAR", Path::Trilinear)
        .value("FOOTPRINT_ASSEMBLY", Path::FootprintAssembly)
        .value("FFM", Path::FFM)
        .value("FFM_TWO_WINDOWS", Path::FFMTwoWindows)
        .value("FFM_COLLAPSED", Path::FFMCollapsed)
        .value("FFM_EXACT", Path::FFMExact)
        .value("EWA", Path::EWA)
        .value("REFERENCE", Path::Reference)
        .value("SUPERSAMPLE", Path::Supersample)
        .value("DEGENERATE", Path::Degenerate)
        .value("LEVEL_FALLBACK", Path::LevelFallback)
        .value("FFM_MIDLINE", Path::FFMMidline)
        .value("INVALID", Path::Invalid);

    py::class_<FilterOptions>(m, "FilterOptions")
        .def(py::init<>())
        .def_readwrite("mode", &FilterOptions::mode)
        .def_readwrite("M", &FilterOptions::M)
        .def_readwrite("snapping", &FilterOptions::snapping)
        .def_readwrite("byte_weights", &FilterOptions::byte_weights)
        .def_readwrite("isotropy_limit", &FilterOptions::isotropy_limit)
        .def_readwrite("two_windows", &FilterOptions::two_windows)
        .def_readwrite("collapsed", &FilterOptions::collapsed)
        .def_readwrite("midline_width", &FilterOptions::midline_width)
        .def_readwrite("exact_window", &FilterOptions::exact_window)
        .def_readwrite("ewa_max_anisotropy", &FilterOptions::ewa_max_anisotropy)
        .def_readwrite("fa_max_probes", &FilterOptions::fa_max_probes)
        .def_readwrite("supersample", &FilterOptions::supersample)
        .def_readwrite("threads", &FilterOptions::threads);

    py::class_<MipMap, std::shared_ptr<MipMap>>(m, "MipMap")
        .def(py::init(&make_mipmap), py::arg("texels"), py::arg("wrap_u"), py::arg("wrap_v"))
        .def_property_readonly("levels", &MipMap::levels)
        .def_property_readonly("channels", &MipMap::channels)
        .def_property_readonly("pyramid_built", &MipMap::pyramid_built)
        .def_property_readonly("wrap_u", &MipMap::wrap_u)
        .def_property_readonly("wrap_v", &MipMap::wrap_v)
        .def("level_shape", [](const MipMap& mip, int l) {
            if (l < 0 || l >= mip.levels()) throw py::index_error("level out of range");
            return py::make_tuple(mip.level(l).height, mip.level(l).width);
        })
        .def("level", &level_array, py::arg("l"));

    m.def("filter", &filter, py::arg("mip"), py::arg("quads"), py::arg("options"));
    m.def("paper_premise", &paper_premise, py::arg("mip"), py::arg("quads"), py::arg("M"), py::arg("snapping"),
          py::arg("threads"));
    m.def("window_shapes", &window_shapes, py::arg("M"));
    m.def("table_weights", &table_weights, py::arg("M"), py::arg("snapping"), py::arg("a"), py::arg("b"),
          py::arg("bytes"), py::arg("cached") = true);
    m.def("paper_structure", &paper_structure, py::arg("M"), py::arg("snapping"), py::arg("a"), py::arg("b"));
    m.def("set_cache_directory", [](const std::string& dir, const std::string& version) {
        TableCache::instance().set_directory(dir, version);
    });
    m.def("set_worker_spin_us", &set_worker_spin_us, py::arg("microseconds"));
    m.def("worker_spin_us", &worker_spin_us);
    m.def("batch_workers", &batch_workers, py::arg("n"), py::arg("mode"), py::arg("threads"));
    m.def("clear_table_memory", [] { TableCache::instance().clear_memory(); });
    m.def("table_cache_stats", [] {
        const auto s = TableCache::instance().stats();
        py::dict d;
        d["built"] = s.built, d["loaded"] = s.loaded, d["rejected"] = s.rejected, d["written"] = s.written;
        return d;
    });
}
