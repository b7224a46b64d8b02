#include "tables.h"

#include <fcntl.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <map>
#include <mutex>
#include <new>
#include <random>
#include <set>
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

std::string file_for(const std::string& directory, const std::string& version, const TableSpec& s) {
    char name[96];
    std::snprintf(name, sizeof name, "ffmip-%s-r%d-M%d-%s-%dx%d.table", version.c_str(), kGeneratorRevision, s.M,
                  s.snapping == Snapping::Midpoint ? "midpoint" : "integer", s.a, s.b);
    return (std::filesystem::path(directory) / name).string();
}

Header header_for(const std::string& version, const TableSpec& s, int64_t triangles) {
    Header h{};
    std::memcpy(h.magic, kMagic, sizeof kMagic);
    h.revision = kGeneratorRevision;
    h.M = s.M, h.snapping = static_cast<int32_t>(s.snapping), h.a = s.a, h.b = s.b;
    h.triangles = triangles;
    h.version_hash = fnv1a(version.data(), version.size());
    return h;
}

// A file descriptor, closed when it goes out of scope.
struct Fd {
    int fd;
    explicit Fd(int f) : fd(f) {}
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    ~Fd() {
        if (fd >= 0) ::close(fd);
    }
};

// Moves exactly size bytes through io (::read or ::write), retried after a
// signal or a short transfer; false on an error or an early end of file.
template <class Byte, class Io>
bool transfer_all(Io io, int fd, Byte* p, size_t size) {
    while (size > 0) {
        const ssize_t moved = io(fd, p, size);
        if (moved < 0 && errno == EINTR) continue;
        if (moved <= 0) return false;
        p += moved, size -= static_cast<size_t>(moved);
    }
    return true;
}

bool read_all(int fd, void* data, size_t size) { return transfer_all(::read, fd, static_cast<char*>(data), size); }

bool write_all(int fd, const void* data, size_t size) {
    return transfer_all(::write, fd, static_cast<const char*>(data), size);
}

enum class Found { Nothing, Table, Rejected };

// The table at path, into out: Table if it is a regular file (not a link) of
// exactly the expected size whose header matches, whose checksum verifies and
// whose weights lie in [0, 1]; Nothing if no file is there (or the folder is
// not one); Rejected for anything else. Never blocks on a FIFO or a device,
// and reads nothing from a file of the wrong size.
Found load(const std::string& path, const std::string& version, const TableSpec& s, WeightTable& out) {
    const Fd in(::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOFOLLOW | O_CLOEXEC));
    if (in.fd < 0) return errno == ENOENT || errno == ENOTDIR ? Found::Nothing : Found::Rejected;
    struct stat st {};
    const int n = s.positions();
    const int64_t triangles = static_cast<int64_t>(n) * (n - 1) * (n - 2) / 6;
    const size_t payload = static_cast<size_t>(triangles) * s.M * sizeof(float);
    if (::fstat(in.fd, &st) != 0 || !S_ISREG(st.st_mode) ||
        static_cast<uint64_t>(st.st_size) != sizeof(Header) + payload)
        return Found::Rejected;
    Header want = header_for(version, s, triangles), got{};
    std::vector<float> weights(payload / sizeof(float));
    if (!read_all(in.fd, &got, sizeof got) || !read_all(in.fd, weights.data(), payload)) return Found::Rejected;
    want.payload_hash = got.payload_hash;
    bool ok = std::memcmp(&want, &got, sizeof want) == 0 && fnv1a(weights.data(), payload) == got.payload_hash;
    for (size_t k = 0; ok && k < weights.size(); ++k) ok = weights[k] >= 0.f && weights[k] <= 1.f;
    if (!ok) return Found::Rejected;
    out.spec = s;
    out.triangles = triangles;
    out.weights = std::move(weights);
    out.byte_weights.resize(out.weights.size());
    for (size_t k = 0; k < out.weights.size(); ++k)
        out.byte_weights[k] = static_cast<uint8_t>(std::lround(255.0 * out.weights[k]));
    return Found::Table;
}

// How store() ended: Written; Failed (the folder is unwritable or the disk
// full: the next process tries again); or Unreplaceable, with rename()'s errno,
// when the table was written but could not take the path (a directory stands
// there, or a file the folder's sticky bit protects).
struct Stored {
    enum { Written, Failed, Unreplaceable } outcome;
    int error;
};

// A temporary name beside path that no one can have planted anything at in
// advance: the process id and 64 random bits.
std::string temporary_for(const std::string& path) {
    std::random_device device;
    const uint64_t bits = (static_cast<uint64_t>(device()) << 32) ^ device();
    char tail[48];
    std::snprintf(tail, sizeof tail, ".%ld.%016llx.tmp", static_cast<long>(::getpid()),
                  static_cast<unsigned long long>(bits));
    return path + tail;
}

// Writes t to a temporary created exclusively (O_EXCL: never an existing file,
// never through a link), flushes it to disk, and renames it over path (rename
// replaces a link or a FIFO standing there, never what a link points to).
Stored store(const std::string& directory, const std::string& path, const std::string& version, const WeightTable& t) {
    std::error_code ec;
    std::filesystem::create_directories(directory, ec);
    const std::string tmp = temporary_for(path);
    Header h = header_for(version, t.spec, t.triangles);
    h.payload_hash = fnv1a(t.weights.data(), t.weights.size() * sizeof(float));
    bool ok;
    {
        const Fd out(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644));
        if (out.fd < 0) return {Stored::Failed, errno};
        ok = write_all(out.fd, &h, sizeof h) && write_all(out.fd, t.weights.data(), t.weights.size() * sizeof(float)) &&
             ::fsync(out.fd) == 0;
    }
    if (ok && ::rename(tmp.c_str(), path.c_str()) == 0) return {Stored::Written, 0};
    const int error = errno;
    ::unlink(tmp.c_str());
    return {ok ? Stored::Unreplaceable : Stored::Failed, error};
}

using Key = std::tuple<int, int, int, int>;

// The cache's state: one object, constructed when the module loads (before any
// thread can ask for a table), its fork handlers registered just after it.
struct CacheState {
    std::mutex mutex;                  // guards all below; never held while a table is built or on disk
    std::condition_variable settled;   // a build ended (a table is in, or its builder threw)
    struct Slot {
        std::shared_ptr<const WeightTable> table;
        bool building = false;  // a thread is building or loading it: wait for that one
    };
    std::map<Key, Slot> slots;
    std::string directory, version;
    std::set<std::string> unusable;  // paths a table could not be written to: left alone, said once
    TableCache::Stats stats;

    // In the child of a fork, whose only thread is the one that forked: the
    // mutex (taken for the fork by the prepare handler, so the state is
    // consistent) and the condition variable (which may record waiters among
    // the parent's other threads) are replaced by fresh ones, and the builds
    // of threads the child does not have are forgotten, for it to redo.
    void reset_in_child() {
        new (&mutex) std::mutex;
        new (&settled) std::condition_variable;
        for (auto it = slots.begin(); it != slots.end();) it = it->second.building ? slots.erase(it) : std::next(it);
    }
};

CacheState cache;

[[maybe_unused]] const int fork_handlers = pthread_atfork([] { cache.mutex.lock(); }, [] { cache.mutex.unlock(); },
                                                          [] { cache.reset_in_child(); });

}  // namespace

TableCache& TableCache::instance() {
    static TableCache instance;
    return instance;
}

std::shared_ptr<const WeightTable> TableCache::get(const TableSpec& spec) {
    const Key key{spec.M, static_cast<int>(spec.snapping), spec.a, spec.b};
    std::unique_lock<std::mutex> lock(cache.mutex);
    for (;;) {
        const CacheState::Slot& slot = cache.slots[key];
        if (slot.table) return slot.table;
        if (!slot.building) break;
        cache.settled.wait(lock);
    }
    cache.slots[key].building = true;
    const std::string directory = cache.directory, version = cache.version;
    const std::string path = directory.empty() ? std::string() : file_for(directory, version, spec);
    const bool use_disk = !path.empty() && !cache.unusable.count(path);
    lock.unlock();

    Found found = Found::Nothing;
    Stored stored{Stored::Failed, 0};
    std::shared_ptr<WeightTable> table;
    try {
        table = std::make_shared<WeightTable>();
        if (use_disk) found = load(path, version, spec, *table);
        if (found != Found::Table) {
            *table = build_table(spec);
            if (use_disk) stored = store(directory, path, version, *table);
        }
    } catch (...) {
        lock.lock();
        cache.slots[key].building = false;
        cache.settled.notify_all();
        throw;
    }

    lock.lock();
    if (found == Found::Table) ++cache.stats.loaded;
    else ++cache.stats.built;
    if (found == Found::Rejected) ++cache.stats.rejected;
    if (stored.outcome == Stored::Written) ++cache.stats.written;
    const bool report = stored.outcome == Stored::Unreplaceable && cache.unusable.insert(path).second;
    CacheState::Slot& slot = cache.slots[key];
    slot.table = table;
    slot.building = false;
    cache.settled.notify_all();
    lock.unlock();
    if (report)
        std::fprintf(stderr, "ffmip: table cache: cannot write %s (%s); that table stays in memory only\n",
                     path.c_str(), std::strerror(stored.error));
    return table;
}

void TableCache::set_directory(const std::string& dir, const std::string& version) {
    std::lock_guard<std::mutex> lock(cache.mutex);
    cache.directory = dir;
    cache.version = version;
    cache.unusable.clear();
}

void TableCache::clear_memory() {
    std::lock_guard<std::mutex> lock(cache.mutex);
    for (auto it = cache.slots.begin(); it != cache.slots.end();)
        it = it->second.building ? std::next(it) : cache.slots.erase(it);
}

TableCache::Stats TableCache::stats() const {
    std::lock_guard<std::mutex> lock(cache.mutex);
    return cache.stats;
}

}  // namespace ffmip
