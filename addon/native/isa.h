// Instruction sets the filter kernels are compiled for, and the one a process
// runs: chosen once, from the CPU or from the FFMIP_ISA environment variable.
//
// Every kernel source (filter.cpp, the FFM parts, EWA, footprint assembly,
// the reference) is compiled once per instruction set into a namespace of its
// own, ffmip::baseline, ffmip::avx2, ffmip::avx512 (CMakeLists.txt); the
// dispatch (dispatch.cpp) calls the active one's batch entry points. The
// copies are the same C++ with FMA contraction off, so each gives the same bits
// as the baseline: the vector code in them works on lanes that are pixels, each
// pixel's arithmetic in the same order, and the wider sets only carry more
// pixels (or wider registers) per instruction.
#pragma once

#include <string>
#include <vector>

// The namespace of the kernel copy a source is compiled into (CMakeLists.txt
// defines it per copy): the kernel headers (sample.h, sampling.h,
// footprint.h, ffm.h, ffm_internal.h) declare their types and functions in
// ffmip::FFMIP_ISA_NS, so that no two copies share a symbol.
#ifndef FFMIP_ISA_NS
#define FFMIP_ISA_NS baseline
#endif

namespace ffmip {

enum class Isa {
    Baseline,  // x86-64-v2 (SSE4.2), what Blender 4.2+ requires; the only one off x86-64
    AVX2,      // x86-64-v3: AVX2, FMA (not contracted), BMI1/2, F16C, LZCNT, MOVBE
    AVX512,    // x86-64-v4: AVX-512 F, BW, CD, DQ, VL
};

// "baseline", "avx2", "avx512".
const char* isa_name(Isa isa);

// The sets this build holds kernels for that this CPU (and its OS) can run,
// baseline first.
std::vector<Isa> supported_isas();

// The set the kernels run: FFMIP_ISA's where that variable is set (and not
// empty), else the widest supported one. Fixed at the first call; throws
// std::invalid_argument, naming the variable and what is possible, where
// FFMIP_ISA names no set or one that this build or CPU cannot run.
Isa active_isa();

}  // namespace ffmip
