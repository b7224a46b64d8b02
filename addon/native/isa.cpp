#include "isa.h"

#include <cstdlib>
#include <stdexcept>

namespace ffmip {

namespace {

// Whether this CPU and its OS run `isa` (the OS must save the wider
// registers: GCC's __builtin_cpu_supports checks XCR0 as well as CPUID), and
// this build holds a copy of the kernels for it.
bool runs(Isa isa) {
    switch (isa) {
        case Isa::Baseline: return true;
#if defined(FFMIP_HAVE_AVX2)
        case Isa::AVX2: return __builtin_cpu_supports("x86-64-v3");
#endif
#if defined(FFMIP_HAVE_AVX512)
        case Isa::AVX512: return __builtin_cpu_supports("x86-64-v4");
#endif
        default: return false;
    }
    return false;
}

constexpr Isa kAll[] = {Isa::Baseline, Isa::AVX2, Isa::AVX512};

std::string names(const std::vector<Isa>& isas) {
    std::string s;
    for (Isa isa : isas) s += (s.empty() ? "" : ", ") + std::string(isa_name(isa));
    return s;
}

Isa choose() {
    const std::vector<Isa> supported = supported_isas();
    const char* forced = std::getenv("FFMIP_ISA");
    if (!forced || !*forced) return supported.back();
    for (Isa isa : kAll) {
        if (isa_name(isa) != std::string(forced)) continue;
        for (Isa s : supported)
            if (s == isa) return isa;
        throw std::invalid_argument("FFMIP_ISA=" + std::string(forced) +
                                    ": this CPU or build cannot run it; it runs " + names(supported));
    }
    throw std::invalid_argument("FFMIP_ISA=" + std::string(forced) +
                                " names no instruction set: baseline, avx2 or avx512 (this CPU runs " +
                                names(supported) + "; unset, the widest runs)");
}

}  // namespace

const char* isa_name(Isa isa) {
    switch (isa) {
        case Isa::Baseline: return "baseline";
        case Isa::AVX2: return "avx2";
        case Isa::AVX512: return "avx512";
    }
    return "?";
}

std::vector<Isa> supported_isas() {
    std::vector<Isa> out;
    for (Isa isa : kAll)
        if (runs(isa)) out.push_back(isa);
    return out;
}

Isa active_isa() {
    // A function-local static: initialised once, thread-safe; where choose()
    // throws, the next call tries again (and throws again).
    static const Isa active = choose();
    return active;
}

}  // namespace ffmip
