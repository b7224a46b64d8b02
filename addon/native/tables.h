// FFM's weighting tables: for a window of a x b texels (a b = M) and a corner
// snapping rule, the exact coverage of every triangle whose corners sit on the
// window's snap positions.
//
// Two structures are built from the same coverage values:
//  * WeightTable, the one filtering uses: complete and indexed by the sorted
//    corner triple (i < j < k), C(n, 3) vectors of M weights. A triangle's
//    coverage does not depend on its corners' order, which the paper names as
//    future work; sorting three indices is three compares.
//  * PaperStructure, the paper's own layout (section 2.2): three pointer stages,
//    one per corner, and W holding vectors only for ordered triples whose first
//    two corners lie on the window's border. It is built for real so that
//    Table 1 is counted from it, and it misses triangles that real footprints
//    produce (NOTES.md); paper_premise() reports which.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "check.h"
#include "options.h"
#include "vec2.h"

namespace ffmip {

// The window shapes FFM uses for a given M: every a x b with a b = M, a and b
// powers of two and at least 2 ("tables with height or width of only one
// texel make no sense"), both orientations, a along u.
std::vector<std::pair<int, int>> window_shapes(int M);
bool valid_M(int M);  // one of options.h's kWindowTexels

// Snap positions along an axis of n window texels: their n mid-points (MS),
// or the n + 1 grid lines that bound them (I).
inline int snap_positions(int n, Snapping snapping) { return snapping == Snapping::Midpoint ? n : n + 1; }

struct TableSpec {
    int M = 16;
    Snapping snapping = Snapping::Midpoint;
    int a = 4, b = 4;  // window in texels along u and v

    int grid_w() const { return snap_positions(a, snapping); }
    int grid_h() const { return snap_positions(b, snapping); }
    int positions() const { return grid_w() * grid_h(); }
    // Snap position p in window texel units.
    Vec2 position(int p) const {
        const int ix = p % grid_w(), iy = p / grid_w();
        const double off = snapping == Snapping::Midpoint ? 0.5 : 0.0;
        return {ix + off, iy + off};
    }
    bool on_border(int p) const {
        const int ix = p % grid_w(), iy = p / grid_w();
        return ix == 0 || iy == 0 || ix == grid_w() - 1 || iy == grid_h() - 1;
    }
};

// Snap positions a table may have; build_table() refuses more. The most any
// shape has is 99: (a + 1)(b + 1) for M = 64, integer snapping, 2 x 32.
constexpr int kMaxPositions = 128;

// C(n, 2) and C(n, 3) for n < kMaxPositions, so that a lookup adds two table
// entries instead of multiplying out and dividing by 6 per pixel.
struct Binomials {
    int32_t c2[kMaxPositions] = {}, c3[kMaxPositions] = {};
    constexpr Binomials() {
        for (int n = 0; n < kMaxPositions; ++n) c2[n] = n * (n - 1) / 2, c3[n] = n * (n - 1) * (n - 2) / 6;
    }
};
inline constexpr Binomials kBinomials{};

// Index of the sorted triple i < j < k (k < kMaxPositions) in the
// combinatorial number system: C(k, 3) + C(j, 2) + i, dense over [0, C(n, 3)).
inline int64_t triple_index(int i, int j, int k) {
    FFMIP_DCHECK(0 <= i && i < j && j < k && k < kMaxPositions);
    return kBinomials.c3[k] + kBinomials.c2[j] + i;
}

struct WeightTable {
    TableSpec spec;
    int64_t triangles = 0;             // C(n, 3)
    std::vector<float> weights;        // [triangle][texel], texel = x + y a, fraction covered 0..1
    std::vector<uint8_t> byte_weights; // the same, round(255 w), as the paper stores them

    // Weight vector (M entries) of the triangle on positions p, q, r; the zero
    // vector when two positions coincide (the triangle has no area).
    template <class T>
    const T* lookup(int p, int q, int r, const std::vector<T>& w) const {
        static const T zero[64] = {};
        if (p > q) std::swap(p, q);
        if (q > r) std::swap(q, r);
        if (p > q) std::swap(p, q);
        if (p == q || q == r) return zero;
        FFMIP_DCHECK(p >= 0 && r < spec.positions() && spec.M <= 64);
        FFMIP_DCHECK(triple_index(p, q, r) < triangles);
        FFMIP_DCHECK(w.size() == static_cast<size_t>(triangles) * spec.M);
        return &w[static_cast<size_t>(triple_index(p, q, r)) * spec.M];
    }
};

// Computes the table from exact triangle-texel coverage.
WeightTable build_table(const TableSpec& spec);

struct PaperStructure {
    std::vector<int32_t> stage1, stage2, stage3;  // pointer stages; -1 where no entry exists
    std::vector<uint8_t> W;                       // byte weight vectors, M each
    size_t pointers() const { return stage1.size() + stage2.size() + stage3.size(); }
};

// The paper's structure, filled from a complete table.
PaperStructure build_paper_structure(const WeightTable& table);

// Whether the paper's structure holds the triangle p, q, r: some ordering puts
// two of its corners on the border first (exactly the entries it populates).
inline bool paper_holds(const TableSpec& spec, int p, int q, int r) {
    return spec.on_border(p) + spec.on_border(q) + spec.on_border(r) >= 2;
}

// ---- Process-wide table cache --------------------------------------------------

// Tables are built on first use, kept in memory, and kept on disk in the cache
// folder (when one is set) under a name keyed by version and parameters.
//
// The folder is untrusted (a shared cache folder, or one another user can
// write): a file is opened without following links or blocking, used only if
// it is a regular file of exactly the expected size whose header matches and
// whose checksum verifies, and anything else is rebuilt. A table is written to
// a temporary created exclusively under a name of its own (never through a
// link planted there), flushed to disk, then renamed into place. A path that
// cannot be replaced (a directory stands there) is reported once on stderr,
// counted once as rejected, and left alone for the rest of the process: that
// table lives in memory only.
//
// Memory: the cache and every filter batch hold tables by reference count, so
// clear_memory() only drops the cache's references; a batch that is running
// keeps its tables until it ends.
//
// Threads and fork(): the cache's mutex is never held while a table is built,
// read or written; a table another thread is building is waited for, not
// built twice. A fork() handler (pthread_atfork) takes the mutex around the
// fork so that the child inherits a consistent cache, and in the child resets
// the mutex and condition variable and forgets the builds of threads that the
// child does not have: the child builds those tables itself.
class TableCache {
  public:
    static TableCache& instance();

    // The table for spec, built or loaded on first call; thread-safe. The
    // caller holds it for as long as it reads it.
    std::shared_ptr<const WeightTable> get(const TableSpec& spec);

    // The cache folder ("" keeps tables in memory only) and the package version
    // that names and stamps its files. Forgets which paths were unusable.
    void set_directory(const std::string& dir, const std::string& version);
    // Drops the cache's references to its tables (the disk cache stays).
    void clear_memory();

    // Counts since start-up: tables built, loaded from disk, files rejected
    // (damaged, stale, not a regular file, or a path that cannot be written),
    // and written.
    struct Stats {
        int built = 0, loaded = 0, rejected = 0, written = 0;
    };
    Stats stats() const;

  private:
    TableCache() = default;
};

}  // namespace ffmip
