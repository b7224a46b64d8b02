// The OpenImageIO TextureSystem as a peer of ffmip's filters: a small program
// that ffmip.report.peers.oiio compiles against the system's OpenImageIO
// (Debian's libopenimageio-dev) and drives over a pipe.
//
//   oiio_texture info
//       One JSON line: the library's version and the SIMD it was built for.
//   oiio_texture maketx TEXELS HEIGHT WIDTH CHANNELS OUT.tx
//       TEXELS: raw float32 [row][column][channel], row 0 at v = 0 (ffmip's
//       order). Writes a tiled float MIPmap as `maketx --filter box` does
//       (the same library call), rows flipped: OIIO's t runs down the file's
//       scanlines, so file scanline y holds ffmip row HEIGHT - 1 - y.
//   oiio_texture serve TX QUADS WRAP_U WRAP_V
//       QUADS: raw float64 [n][4 corners][u, v]; WRAP_*: repeat, clamp,
//       black or mirror (ffmip's names). Then reads commands on stdin, one a
//       line, and answers each with one line on stdout:
//         colors MODE OUT     filter every quad with MODE, write n x channels
//                             float32 to OUT; answers "ok"
//         time MODE REPEATS   REPEATS timed passes (the first time MODE is
//                             timed, after one untimed pass); answers their
//                             ns per pixel, space-separated
//         stats               the texture cache's counts, one JSON line:
//                             tiles_created, redundant_tiles (tiles read
//                             again after eviction), bytes_read
//       MODE: "trilinear" (MipModeTrilinear, InterpBilinear) or
//       "aniso<N>-<interp>" (MipModeAniso, anisotropic = N, interp one of
//       closest, bilinear, bicubic, smartbicubic). End of input ends it.
//       Errors answer "error: ..." and the program goes on.
//
// One lookup per pixel through TextureSystem::texture with a texture handle
// and per-thread info, the fastest single-point call; OIIO 2.4's batched
// call (TextureOptBatch) loops over single lookups, so it would gain nothing.
// Everything runs on the calling thread.
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

using namespace OIIO;

namespace {

struct Failure : std::runtime_error {
    using std::runtime_error::runtime_error;
};

template <typename T>
std::vector<T> read_raw(const std::string& path) {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) throw Failure("cannot open " + path);
    const std::streamsize bytes = in.tellg();
    if (bytes % static_cast<std::streamsize>(sizeof(T)) != 0)
        throw Failure(path + " is not a whole number of " + std::to_string(sizeof(T)) + "-byte values");
    std::vector<T> data(static_cast<size_t>(bytes) / sizeof(T));
    in.seekg(0);
    in.read(reinterpret_cast<char*>(data.data()), bytes);
    if (!in) throw Failure("cannot read " + path);
    return data;
}

template <typename T>
void write_raw(const std::string& path, const std::vector<T>& data) {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size() * sizeof(T)));
    if (!out) throw Failure("cannot write " + path);
}

int positive(const std::string& text, const char* what) {
    char* end = nullptr;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (end == text.c_str() || *end != '\0' || v < 1 || v > (1 << 20))
        throw Failure(std::string(what) + " must be a positive integer, got '" + text + "'");
    return static_cast<int>(v);
}

// ---- info -------------------------------------------------------------------

int info() {
    std::string simd, hardware;
    OIIO::getattribute("oiio:simd", simd);  // what the library was compiled for
    OIIO::getattribute("hw:simd", hardware);
    const int v = openimageio_version();  // the library loaded, not the header
    std::printf("{\"version\": \"%d.%d.%d\", \"header_version\": \"%s\", \"simd\": \"%s\", \"hw_simd\": \"%s\"}\n",
                v / 10000, v / 100 % 100, v % 100, OIIO_VERSION_STRING, simd.c_str(), hardware.c_str());
    return 0;
}

// ---- maketx -----------------------------------------------------------------

int maketx(const std::string& texels_path, int height, int width, int channels, const std::string& out) {
    const std::vector<float> texels = read_raw<float>(texels_path);
    if (texels.size() != static_cast<size_t>(height) * width * channels)
        throw Failure(texels_path + " holds " + std::to_string(texels.size()) + " floats, not " +
                      std::to_string(height) + " x " + std::to_string(width) + " x " + std::to_string(channels));
    ImageSpec spec(width, height, channels, TypeDesc::FLOAT);
    spec.alpha_channel = -1;  // every channel is data: nothing is premultiplied
    ImageBuf buf(spec);
    const size_t row = static_cast<size_t>(width) * channels;
    for (int y = 0; y < height; ++y) {
        const float* src = texels.data() + static_cast<size_t>(height - 1 - y) * row;
        buf.set_pixels(ROI(0, width, y, y + 1, 0, 1, 0, channels), TypeDesc::FLOAT, src);
    }
    ImageSpec config;
    config.format = TypeDesc::FLOAT;
    config.tile_width = config.tile_height = 64;
    config.attribute("maketx:filtername", "box");  // the default "" resamples bilinearly
    if (!ImageBufAlgo::make_texture(ImageBufAlgo::MakeTxTexture, buf, out, config))
        throw Failure("make_texture: " + OIIO::geterror());
    return 0;
}

// ---- serve ------------------------------------------------------------------

TextureOpt::Wrap wrap_of(const std::string& name) {
    if (name == "repeat") return TextureOpt::WrapPeriodic;
    if (name == "clamp") return TextureOpt::WrapClamp;
    if (name == "black") return TextureOpt::WrapBlack;
    if (name == "mirror") return TextureOpt::WrapMirror;
    throw Failure("wrap must be repeat, clamp, black or mirror, got '" + name + "'");
}

// The whole periods to take off a coordinate before it becomes float, so that
// far from the origin it keeps the precision it has near [0, 1] (as ffmip's
// make_footprint shifts its corners); the wrap makes the shift invisible.
double period_shift(double x, TextureOpt::Wrap wrap) {
    if (wrap == TextureOpt::WrapPeriodic) return std::floor(x);
    if (wrap == TextureOpt::WrapMirror) return 2 * std::floor(0.5 * x);
    return 0.0;
}

TextureOpt options_of(const std::string& mode, TextureOpt::Wrap swrap, TextureOpt::Wrap twrap) {
    TextureOpt opt;
    opt.swrap = swrap;
    opt.twrap = twrap;
    if (mode == "trilinear") {
        opt.mipmode = TextureOpt::MipModeTrilinear;
        opt.interpmode = TextureOpt::InterpBilinear;
        return opt;
    }
    const size_t dash = mode.find('-');
    if (mode.compare(0, 5, "aniso") != 0 || dash == std::string::npos)
        throw Failure("mode must be trilinear or aniso<N>-<interp>, got '" + mode + "'");
    opt.mipmode = TextureOpt::MipModeAniso;
    opt.anisotropic = positive(mode.substr(5, dash - 5), "the anisotropy cap");
    const std::string interp = mode.substr(dash + 1);
    if (interp == "closest") opt.interpmode = TextureOpt::InterpClosest;
    else if (interp == "bilinear") opt.interpmode = TextureOpt::InterpBilinear;
    else if (interp == "bicubic") opt.interpmode = TextureOpt::InterpBicubic;
    else if (interp == "smartbicubic") opt.interpmode = TextureOpt::InterpSmartBicubic;
    else throw Failure("interpolation must be closest, bilinear, bicubic or smartbicubic, got '" + interp + "'");
    return opt;
}

class Server {
public:
    Server(const std::string& tx, const std::string& quads_path, TextureOpt::Wrap swrap, TextureOpt::Wrap twrap)
        : quads_(read_raw<double>(quads_path)), swrap_(swrap), twrap_(twrap) {
        if (quads_.size() % 8 != 0) throw Failure(quads_path + " is not a whole number of quads (8 float64 each)");
        // A cache that holds the whole texture once the untimed pass has read
        // it: no tile is evicted or reread during a timed pass. The .tx is
        // tiled and MIPmapped already, so nothing is made up on the fly.
        ts_ = TextureSystem::create(false);
        ts_->attribute("max_memory_MB", 16384.0f);
        ts_->attribute("autotile", 0);
        ts_->attribute("automip", 0);
        handle_ = ts_->get_texture_handle(ustring(tx));
        const ImageSpec* spec = handle_ ? ts_->imagespec(handle_, nullptr) : nullptr;
        if (!spec) throw Failure("cannot open texture " + tx + ": " + ts_->geterror());
        channels_ = spec->nchannels;
        thread_ = ts_->get_perthread_info();
    }
    ~Server() { TextureSystem::destroy(ts_); }

    size_t count() const { return quads_.size() / 8; }

    // Filters every quad; colours n x channels.
    void run(const TextureOpt& base, std::vector<float>& colors) {
        TextureOpt opt = base;
        colors.assign(count() * channels_, 0.f);
        for (size_t k = 0; k < count(); ++k) lookup(&quads_[8 * k], opt, &colors[k * channels_]);
    }

    std::string serve_line(const std::string& line) {
        std::istringstream words(line);
        std::string command, mode, arg;
        words >> command >> mode >> arg;
        if (command == "colors" && !arg.empty()) {
            std::vector<float> colors;
            run(options_of(mode, swrap_, twrap_), colors);
            write_raw(arg, colors);
            return "ok";
        }
        if (command == "time" && !arg.empty()) {
            const TextureOpt opt = options_of(mode, swrap_, twrap_);
            const int repeats = positive(arg, "REPEATS");
            std::vector<float> colors;
            // Warm-up, once per mode: every tile the mode reads is then cached.
            if (warmed_.insert(mode).second) run(opt, colors);
            std::ostringstream times;
            for (int r = 0; r < repeats; ++r) {
                const auto start = std::chrono::steady_clock::now();
                run(opt, colors);
                const std::chrono::duration<double, std::nano> took = std::chrono::steady_clock::now() - start;
                times << (r ? " " : "") << took.count() / std::max<size_t>(count(), 1);
            }
            return times.str();
        }
        if (command == "stats" && mode.empty()) return stats();
        throw Failure("commands are 'colors MODE OUT', 'time MODE REPEATS' and 'stats', got '" + line + "'");
    }

private:
    std::string stats() {
        int tiles = 0;
        int64_t redundant = 0, bytes = 0;
        ts_->getattribute("stat:tiles_created", tiles);
        ts_->get_texture_info(handle_, thread_, 0, ustring("stat:redundant_tiles"), TypeInt64, &redundant);
        ts_->get_texture_info(handle_, thread_, 0, ustring("stat:bytesread"), TypeInt64, &bytes);
        std::ostringstream out;
        out << "{\"tiles_created\": " << tiles << ", \"redundant_tiles\": " << redundant
            << ", \"bytes_read\": " << bytes << "}";
        return out.str();
    }

    // One pixel: the centre and the full pixel-to-pixel derivatives from the
    // quad (the same centre and edge mid-point derivatives as ffmip's
    // footprint.h), t = 1 - v, then one texture call.
    void lookup(const double* c, TextureOpt& opt, float* out) {
        const double u0 = c[0], v0 = c[1], u1 = c[2], v1 = c[3], u2 = c[4], v2 = c[5], u3 = c[6], v3 = c[7];
        // Derivatives: corner 0 -> 1 runs along the pixel row (x), 0 -> 3 along
        // the column (y); each is the mean of a pair of opposite edges, i.e.
        // the vector between the mid-points of the other two edges.
        const double dudx = 0.5 * ((u1 - u0) + (u2 - u3)), dvdx = 0.5 * ((v1 - v0) + (v2 - v3));
        const double dudy = 0.5 * ((u3 - u0) + (u2 - u1)), dvdy = 0.5 * ((v3 - v0) + (v2 - v1));
        // Centre: where the diagonals cross (exact under a projective map),
        // else the corner mean, with footprint.h's test.
        const double d1u = u2 - u0, d1v = v2 - v0, d2u = u3 - u1, d2v = v3 - v1, eu = u1 - u0, ev = v1 - v0;
        const double den = d1u * d2v - d1v * d2u, tn = eu * d2v - ev * d2u, sn = eu * d1v - ev * d1u;
        const bool parallel = den * den <= 1e-24 * ((d1u * d1u + d1v * d1v) * (d2u * d2u + d2v * d2v));
        const bool crosses = !parallel && (den > 0 ? (tn > 0 && tn < den && sn > 0 && sn < den)
                                                   : (tn < 0 && tn > den && sn < 0 && sn > den));
        double s, t;
        if (crosses) {
            s = u0 + d1u * (tn / den);
            t = 1.0 - (v0 + d1v * (tn / den));
        } else {
            s = 0.25 * (u0 + u1 + u2 + u3);
            t = 1.0 - 0.25 * (v0 + v1 + v2 + v3);
        }
        s -= period_shift(s, swrap_);
        t -= period_shift(t, twrap_);
        ts_->texture(handle_, thread_, opt, static_cast<float>(s), static_cast<float>(t), static_cast<float>(dudx),
                     static_cast<float>(-dvdx), static_cast<float>(dudy), static_cast<float>(-dvdy), channels_, out);
    }

    std::vector<double> quads_;
    TextureOpt::Wrap swrap_, twrap_;
    TextureSystem* ts_ = nullptr;
    TextureSystem::TextureHandle* handle_ = nullptr;
    TextureSystem::Perthread* thread_ = nullptr;
    int channels_ = 0;
    std::set<std::string> warmed_;  // modes timed before
};

int serve(const std::string& tx, const std::string& quads, const std::string& wrap_u, const std::string& wrap_v) {
    OIIO::attribute("threads", 1);
    Server server(tx, quads, wrap_of(wrap_u), wrap_of(wrap_v));
    std::cout << "ready " << server.count() << std::endl;
    std::string line;
    while (std::getline(std::cin, line)) {
        if (line.empty()) continue;
        try {
            std::cout << server.serve_line(line) << std::endl;
        } catch (const Failure& e) {
            std::cout << "error: " << e.what() << std::endl;
        }
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    const std::vector<std::string> a(argv + 1, argv + argc);
    try {
        if (a.size() == 1 && a[0] == "info") return info();
        if (a.size() == 6 && a[0] == "maketx")
            return maketx(a[1], positive(a[2], "HEIGHT"), positive(a[3], "WIDTH"), positive(a[4], "CHANNELS"), a[5]);
        if (a.size() == 5 && a[0] == "serve") return serve(a[1], a[2], a[3], a[4]);
        std::fprintf(stderr,
                     "usage: oiio_texture info | maketx TEXELS HEIGHT WIDTH CHANNELS OUT.tx"
                     " | serve TX QUADS WRAP_U WRAP_V\n");
        return 2;
    } catch (const Failure& e) {
        std::fprintf(stderr, "oiio_texture: %s\n", e.what());
        return 1;
    }
}
