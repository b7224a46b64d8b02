// Python bindings (module ffmip._native). Argument checking with named errors
// lives in the Python layer (ffmip/api.py); this layer converts arrays, releases
// the GIL around the work, and re-checks what memory safety depends on.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <stdexcept>
#include <type_traits>

#include "filter.h"
#include "isa.h"
#include "mipmap.h"
#include "options.h"
#include "parallel.h"
#include "prefetch.h"
#include "tables.h"

namespace py = pybind11;
using namespace ffmip;
void register_raster(py::module_& m);  // raster_bindings.cpp

// Runs work() with the GIL released, stoppable by a signal (Ctrl-C). Every
// InterruptScope::kInterruptPoll the calling thread takes the GIL and runs the
// pending signals' Python handlers (PyErr_CheckSignals; it does nothing off
// the main thread, where Python delivers no signal). A handler that raises,
// as SIGINT's default does with KeyboardInterrupt, stops the work (parallel.h)
// and its exception is raised here: the caller drops what work() wrote, and
// the worker pool is ready for the next call. Declared again in raster_bindings.cpp.
void run_without_gil(const std::function<void()>& work) {
    InterruptScope scope([] {
        // Once the interpreter finalizes, a thread that takes the GIL exits
        // (pthread_exit) in the middle of the work: a thread left running at
        // exit polls no more, and takes the GIL only when its work is done.
#if PY_VERSION_HEX >= 0x030D0000
        if (Py_IsFinalizing()) return false;
#else
        if (_Py_IsFinalizing()) return false;
#endif
        py::gil_scoped_acquire gil;
        return PyErr_CheckSignals() != 0;
    });
    {
        py::gil_scoped_release release;
        try {
            work();
        } catch (const Interrupted&) {
            // scope.stopped(): handled below, with the GIL.
        }
    }
    // Stopped, thrown or not: the handler's exception is pending.
    if (scope.stopped()) throw py::error_already_set();
}

namespace {

using F32 = py::array_t<float, py::array::c_style | py::array::forcecast>;
using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::shared_ptr<MipMap> make_mipmap(const F32& texels, Wrap wrap_u, Wrap wrap_v) {
    if (texels.ndim() != 3) throw std::invalid_argument("texels must have shape (H, W, C)");
    const auto H = texels.shape(0), W = texels.shape(1), C = texels.shape(2);
    const float* data = texels.data();
    std::shared_ptr<MipMap> mip;
    run_without_gil([&] {
        mip = std::make_shared<MipMap>(data, static_cast<int>(H), static_cast<int>(W), static_cast<int>(C), wrap_u, wrap_v);
    });
    return mip;
}

py::array_t<float> level_array(const MipMap& mip, int l) {
    if (l < 0 || l >= mip.levels()) throw py::index_error("level out of range");
    if (l > 0) run_without_gil([&] { mip.build_pyramid(); });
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

// Whether a field's value lies in its options.h range (NaN fails every bound).
template <class T>
bool in_range(T value, double minimum, double maximum, IntChoices choices) {
    if constexpr (std::is_same_v<T, double>) {
        if (!std::isfinite(value)) return false;
    }
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
        const double v = static_cast<double>(value);
        if (!std::isnan(minimum) && !(v >= minimum)) return false;
        if (!std::isnan(maximum) && !(v <= maximum)) return false;
        if (choices.values && std::find(choices.values, choices.values + choices.count, value) ==
                                  choices.values + choices.count)
            return false;
    }
    return true;
}

// Re-checks every field's range (ffmip's Python layer checks them first, with
// friendlier messages): out-of-range budgets would index past tables and buffers.
void check_options(const FilterOptions& opt) {
#define FFMIP_CHECK_FIELD(type, name, default_value, minimum, maximum, choices, doc) \
    if (!in_range(opt.name, minimum, maximum, choices))                             \
        throw std::invalid_argument("FilterOptions." #name " is out of its range (options.h)");
    FFMIP_FILTER_OPTION_FIELDS(FFMIP_CHECK_FIELD)
#undef FFMIP_CHECK_FIELD
}

// The Python kind of a field of C++ type T.
template <class T>
const char* kind_of() {
    if constexpr (std::is_enum_v<T>) return "enum";
    else if constexpr (std::is_same_v<T, bool>) return "bool";
    else if constexpr (std::is_integral_v<T>) return "int";
    else return "float";
}

// A bound as Python: None where there is none, an int for an int field.
template <class T>
py::object bound(double value) {
    if (std::isnan(value)) return py::none();
    if constexpr (std::is_integral_v<T>) return py::int_(static_cast<long long>(value));
    else return py::float_(value);
}

// One field's metadata (see filter_option_fields' docstring below).
template <class T>
py::dict field_info(const char* name, const T& default_value, double minimum, double maximum,
                    IntChoices choices, const char* doc) {
    py::dict d;
    d["name"] = name;
    d["kind"] = kind_of<T>();
    py::object choice_list = py::none();
    if constexpr (std::is_enum_v<T>) {
        // Enum defaults and choices are the bound enum's Python member names.
        const py::object member = py::cast(default_value);
        d["default"] = member.attr("name");
        py::list names;
        for (const auto& item : py::type::of(member).attr("__members__").cast<py::dict>()) names.append(item.first);
        choice_list = py::tuple(names);
    } else {
        d["default"] = default_value;
        if (choices.values) {
            py::list values;
            for (int k = 0; k < choices.count; ++k) values.append(choices.values[k]);
            choice_list = py::tuple(values);
        }
    }
    d["doc"] = doc;
    d["choices"] = choice_list;
    d["minimum"] = bound<T>(minimum);
    d["maximum"] = bound<T>(maximum);
    return d;
}

py::list filter_option_fields() {
    const FilterOptions defaults;
    py::list fields;
#define FFMIP_FIELD_INFO(type, name, default_value, minimum, maximum, choices, doc) \
    fields.append(field_info<type>(#name, defaults.name, minimum, maximum, choices, doc));
    FFMIP_FILTER_OPTION_FIELDS(FFMIP_FIELD_INFO)
#undef FFMIP_FIELD_INFO
    return fields;
}

// Binds an options.h enum whose values are 0, 1, ... in the order of names.
template <class E, size_t N>
void bind_enum(py::module_& m, const char* python_name, const char* const (&names)[N]) {
    py::enum_<E> e(m, python_name);
    for (size_t k = 0; k < N; ++k) e.value(names[k], static_cast<E>(k));
}

py::tuple filter(const MipMap& mip, const F64& quads, const FilterOptions& opt) {
    const int64_t n = check_quads(quads);
    check_options(opt);
    py::array_t<float> colors({n, static_cast<int64_t>(mip.channels())});
    py::array_t<float> level(n);
    py::array_t<int32_t> texels(n);
    py::array_t<uint8_t> path(n);
    const FilterOutput out{colors.mutable_data(), level.mutable_data(), texels.mutable_data(), path.mutable_data()};
    const double* q = quads.data();
    run_without_gil([&] { filter_batch(mip, q, n, opt, out); });
    return py::make_tuple(colors, level, texels, path);
}

py::array_t<uint8_t> paper_premise(const MipMap& mip, const F64& quads, int M, Snapping snapping, int threads) {
    const int64_t n = check_quads(quads);
    if (!valid_M(M)) throw std::invalid_argument("M must be 8, 16, 32 or 64");
    py::array_t<uint8_t> result(n);
    uint8_t* r = result.mutable_data();
    const double* q = quads.data();
    run_without_gil([&] { paper_premise_batch(mip, q, n, M, snapping, threads, r); });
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
    std::shared_ptr<const WeightTable> held;  // keeps a cached table alive while it is copied
    const WeightTable* t;
    run_without_gil([&] {
        if (cached) {
            held = TableCache::instance().get(spec);
            t = held.get();
        } else {
            fresh = std::make_unique<WeightTable>(build_table(spec));
            t = fresh.get();
        }
    });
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
    run_without_gil([&] {
        const WeightTable t = build_table(spec);
        const PaperStructure ps = build_paper_structure(t);
        stage[0] = ps.stage1.size(), stage[1] = ps.stage2.size(), stage[2] = ps.stage3.size();
        w = ps.W.size();
        pointers = ps.pointers();
    });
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

    py::enum_<Wrap>(m, "Wrap")
        .value("repeat", Wrap::Repeat)
        .value("clamp", Wrap::Clamp)
        .value("black", Wrap::Black)
        .value("mirror", Wrap::Mirror);
    bind_enum<Mode>(m, "Mode", kModeNames);
    bind_enum<Snapping>(m, "Snapping", kSnappingNames);
    bind_enum<Collapsed>(m, "Collapsed", kCollapsedNames);
    bind_enum<ExactWindow>(m, "ExactWindow", kExactWindowNames);
    bind_enum<Weights>(m, "Weights", kWeightsNames);
    bind_enum<Preset>(m, "Preset", kPresetNames);
    py::enum_<FilterPath>(m, "FilterPath")
        .value("NEAREST", FilterPath::Nearest)
        .value("BILINEAR", FilterPath::Bilinear)
        .value("TRILINEAR", FilterPath::Trilinear)
        .value("FOOTPRINT_ASSEMBLY", FilterPath::FootprintAssembly)
        .value("FFM", FilterPath::FFM)
        .value("FFM_TWO_WINDOWS", FilterPath::FFMTwoWindows)
        .value("FFM_COLLAPSED", FilterPath::FFMCollapsed)
        .value("FFM_EXACT", FilterPath::FFMExact)
        .value("EWA", FilterPath::EWA)
        .value("REFERENCE", FilterPath::Reference)
        .value("SUPERSAMPLE", FilterPath::Supersample)
        .value("DEGENERATE", FilterPath::Degenerate)
        .value("LEVEL_FALLBACK", FilterPath::LevelFallback)
        .value("FFM_MIDLINE", FilterPath::FFMMidline)
        .value("INVALID", FilterPath::Invalid);

    py::class_<FilterOptions> options(m, "FilterOptions");
    options.def(py::init<>());
#define FFMIP_BIND_FIELD(type, name, default_value, minimum, maximum, choices, doc) \
    options.def_readwrite(#name, &FilterOptions::name, doc);
    FFMIP_FILTER_OPTION_FIELDS(FFMIP_BIND_FIELD)
#undef FFMIP_BIND_FIELD
    m.def("filter_option_fields", &filter_option_fields,
          "FilterOptions' fields in struct order, as dicts: name, kind (enum, int, float or bool), "
          "default (an enum's as its member name), doc, choices (a tuple or None), minimum and "
          "maximum (inclusive, None where unbounded). From options.h.");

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

    // The kernel copy is chosen here, at import: a FFMIP_ISA that names no set,
    // or one this CPU cannot run, fails the import with isa.h's message.
    const Isa active = active_isa();
    m.def("isa", [active] { return std::string(isa_name(active)); },
          "The instruction set whose kernel copy filters in this process: baseline, avx2 or avx512.");
    m.def("supported_isas", [] {
        std::vector<std::string> names;
        for (Isa isa : supported_isas()) names.push_back(isa_name(isa));
        return names;
    }, "The instruction sets this build and CPU can run, baseline first (FFMIP_ISA forces one).");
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
    // benchmarks/prefetch.py's switch (prefetch.h): "scattered", "always" or
    // "never"; returns the policy before.
    static const char* const kPrefetchPolicies[] = {"scattered", "always", "never"};
    m.def("set_prefetch_policy", [](const std::string& name) {
        for (int p = 0; p < 3; ++p)
            if (name == kPrefetchPolicies[p])
                return std::string(kPrefetchPolicies[static_cast<int>(set_prefetch_policy(static_cast<PrefetchPolicy>(p)))]);
        throw py::value_error("prefetch policy must be one of scattered, always, never; got '" + name + "'");
    }, py::arg("policy"));
    m.def("prefetch_policy", [] { return std::string(kPrefetchPolicies[static_cast<int>(prefetch_policy())]); });
    m.def("set_reference_sums_budget", &RowPrefix::set_budget, py::arg("bytes"));
    m.def("reference_sums_budget", &RowPrefix::budget);
    m.def("batch_workers", &batch_workers, py::arg("n"), py::arg("mode"), py::arg("threads"));
    m.def("clear_table_memory", [] { TableCache::instance().clear_memory(); });
    m.def("table_cache_stats", [] {
        const auto s = TableCache::instance().stats();
        py::dict d;
        d["built"] = s.built, d["loaded"] = s.loaded, d["rejected"] = s.rejected, d["written"] = s.written;
        return d;
    });
}
