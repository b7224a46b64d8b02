#include "tables.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <tuple>

#include "coverage.h"
#include "parallel.h"

namespace ffmip {

bool valid_M(int M) { return std::find(std::begin(kWindowTexels), std::end(kWindowTexels), M) != std::end(kWindowTexels); }

std::vector<std::pair<int, int>> window_shapes(int M) {
    std::vector<std::pair<int, int>> shapes;
    for (int a = 2; a <= M / 2; a *= 2) shapes.emplace_back(a, M / a);
    return shapes;
}

// ---- Table generation ------------------------------------------------------------

WeightTable build_table(const TableSpec& spec) {
    WeightTable t;
    t.spec = spec;
    const int n = spec.positions();
    if (n > kMaxPositions) throw std::invalid_argument("table has more snap positions than triple_index() covers");
    t.triangles = static_cast<int64_t>(n) * (n - 1) * (n - 2) / 6;
    t.weights.assign(static_cast<size_t>(t.triangles) * spec.M, 0.f);
    for (int k = 2; k < n; ++k) {
        check_interrupt();  // parallel.h: large tables are long to build
        for (int j = 1; j < k; ++j)
            for (int i = 0; i < j; ++i) {
                const Vec2 tri[3] = {spec.position(i), spec.position(j), spec.position(k)};
                // Collinear corners cover nothing: leave exact zeros rather than
                // the accumulation's rounding noise (positions are exact halves).
                if (cross(tri[1] - tri[0], tri[2] - tri[0]) == 0) continue;
                CoverageGrid grid(0, 0, spec.a, spec.b);
                grid.add_polygon(tri, 3);
                grid.finish();
                float* w = &t.weights[static_cast<size_t>(triple_index(i, j, k)) * spec.M];
                for (int y = 0; y < spec.b; ++y)
                    for (int x = 0; x < spec.a; ++x) w[x + y * spec.a] = static_cast<float>(grid.coverage(x, y));
            }
    }
    t.byte_weights.resize(t.weights.size());
    for (size_t k = 0; k < t.weights.size(); ++k)
        t.byte_weights[k] = static_cast<uint8_t>(std::lround(255.0 * t.weights[k]));
    return t;
}

// ---- The paper's structure ----------------------------------------------------

PaperStructure build_paper_structure(const WeightTable& table) {
    const TableSpec& s = table.spec;
    const int n = s.positions();
    PaperStructure ps;
    // Stage 1: one pointer per first corner, to its block of n - 1 second corners.
    // Stage 2: one pointer per (first, second), to its block of n - 2 third corners.
    // Stage 3: one pointer per ordered triple, to a vector in W, or -1.
    ps.stage1.resize(n);
    ps.stage2.resize(static_cast<size_t>(n) * (n - 1));
    ps.stage3.assign(static_cast<size_t>(n) * (n - 1) * (n - 2), -1);
    int32_t vectors = 0;
    for (int p = 0; p < n; ++p) {
        ps.stage1[p] = p * (n - 1);
        for (int qi = 0; qi < n - 1; ++qi) {
            const int q = qi < p ? qi : qi + 1;
            const size_t s2 = static_cast<size_t>(p) * (n - 1) + qi;
            ps.stage2[s2] = static_cast<int32_t>(s2 * (n - 2));
            if (!s.on_border(p) || !s.on_border(q)) continue;
            for (int ri = 0, r = 0; r < n; ++r) {
                if (r == p || r == q) continue;
                ps.stage3[s2 * (n - 2) + ri++] = vectors++;
                const uint8_t* w = table.lookup(p, q, r, table.byte_weights);
                ps.W.insert(ps.W.end(), w, w + s.M);
            }
        }
    }
    return ps;
}

// ---- Cache -----------------------------------------------------------------------

namespace {

constexpr char kMagic[8] = {'F', 'F', 'M', 'I', 'P', 'W', 'T', '1'};
// Bumped whenever build_table's output changes, so that files written by an
// older generator under the same package version are never loaded.
constexpr int kGeneratorRevision = 2;

uint64_t fnv1a(const void* data, size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    uint64_t h = 1469598103934665603ull;
    for (size_t k = 0; k < size; ++k) h = (h ^ p[k]) * 1099511628211ull;
    return h;
}

struct Header {
    char magic[8];
    int32_t revision, M, snapping, a, b;
    int64_t triangles;
    uint64_t version_hash, payload_hash;
};

}  // namespace

struct TableCache::Impl {
    std::mutex mutex;
    std::map<std::tuple<int, int, int, int>, std::unique_ptr<WeightTable>> tables;
    std::string directory, version;
    Stats stats;

    std::filesystem::path file_for(const TableSpec& s) const {
        char name[96];
        std::snprintf(name, sizeof name, "ffmip-%s-r%d-M%d-%s-%dx%d.table", version.c_str(), kGeneratorRevision, s.M,
                      s.snapping == Snapping::Midpoint ? "midpoint" : "integer", s.a, s.b);
        return std::filesystem::path(directory) / name;
    }

    Header header_for(const TableSpec& s, int64_t triangles) const {
        Header h{};
        std::memcpy(h.magic, kMagic, sizeof kMagic);
        h.revision = kGeneratorRevision;
        h.M = s.M, h.snapping = static_cast<int32_t>(s.snapping), h.a = s.a, h.b = s.b;
        h.triangles = triangles;
        h.version_hash = fnv1a(version.data(), version.size());
        return h;
    }

    // Loads and verifies; false (and the file counted as rejected) on any mismatch.
    bool load(const TableSpec& s, WeightTable& out) {
        const auto path = file_for(s);
        std::ifstream in(path, std::ios::binary);
        if (!in) return false;
        const int n = s.positions();
        const int64_t triangles = static_cast<int64_t>(n) * (n - 1) * (n - 2) / 6;
        Header want = header_for(s, triangles), got{};
        std::vector<float> weights(static_cast<size_t>(triangles) * s.M);
        in.read(reinterpret_cast<char*>(&got), sizeof got);
        in.read(reinterpret_cast<char*>(weights.data()), static_cast<std::streamsize>(weights.size() * sizeof(float)));
        const bool complete = in.gcount() == static_cast<std::streamsize>(weights.size() * sizeof(float)) &&
                              in.peek() == std::char_traits<char>::eof();
        want.payload_hash = got.payload_hash;
        bool ok = complete && std::memcmp(&want, &got, sizeof want) == 0 &&
                  fnv1a(weights.data(), weights.size() * sizeof(float)) == got.payload_hash;
        for (size_t k = 0; ok && k < weights.size(); ++k) ok = weights[k] >= 0.f && weights[k] <= 1.f;
        if (!ok) {
            ++stats.rejected;
            return false;
        }
        out.spec = s;
        out.triangles = triangles;
        out.weights = std::move(weights);
        out.byte_weights.resize(out.weights.size());
        for (size_t k = 0; k < out.weights.size(); ++k)
            out.byte_weights[k] = static_cast<uint8_t>(std::lround(255.0 * out.weights[k]));
        ++stats.loaded;
        return true;
    }

    void store(const WeightTable& t) {
        std::error_code ec;
        std::filesystem::create_directories(directory, ec);
        const auto path = file_for(t.spec);
        auto tmp = path;
        tmp += ".tmp";
        Header h = header_for(t.spec, t.triangles);
        h.payload_hash = fnv1a(t.weights.data(), t.weights.size() * sizeof(float));
        {
            std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
            if (!out) return;  // an unwritable cache only costs a rebuild next time
            out.write(reinterpret_cast<const char*>(&h), sizeof h);
            out.write(reinterpret_cast<const char*>(t.weights.data()),
                      static_cast<std::streamsize>(t.weights.size() * sizeof(float)));
            if (!out) {
                out.close();
                std::filesystem::remove(tmp, ec);
                return;
            }
        }
        std::filesystem::rename(tmp, path, ec);
        if (ec) std::filesystem::remove(tmp, ec);
        else ++stats.written;
    }
};

TableCache& TableCache::instance() {
    static TableCache cache;
    return cache;
}

TableCache::Impl& TableCache::impl() {
    static Impl impl;
    return impl;
}

const WeightTable& TableCache::get(const TableSpec& spec) {
    Impl& im = impl();
    std::lock_guard<std::mutex> lock(im.mutex);
    auto key = std::make_tuple(spec.M, static_cast<int>(spec.snapping), spec.a, spec.b);
    auto it = im.tables.find(key);
    if (it != im.tables.end()) return *it->second;
    auto table = std::make_unique<WeightTable>();
    const bool use_disk = !im.directory.empty();
    if (!use_disk || !im.load(spec, *table)) {
        *table = build_table(spec);
        ++im.stats.built;
        if (use_disk) im.store(*table);
    }
    return *im.tables.emplace(key, std::move(table)).first->second;
}

void TableCache::set_directory(const std::string& dir, const std::string& version) {
    Impl& im = impl();
    std::lock_guard<std::mutex> lock(im.mutex);
    im.directory = dir;
    im.version = version;
}

void TableCache::clear_memory() {
    Impl& im = impl();
    std::lock_guard<std::mutex> lock(im.mutex);
    im.tables.clear();
}

TableCache::Stats TableCache::stats() const {
    Impl& im = const_cast<TableCache*>(this)->impl();
    std::lock_guard<std::mutex> lock(im.mutex);
    return im.stats;
}

}  // namespace ffmip
