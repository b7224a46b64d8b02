// Opens a kernel source's code for the instruction set it is compiled for:
// include after the last #include of the file, and isa_end.h at its end.
// isa.h names the copy's namespace. The set's instructions are enabled by a target pragma rather
// than by -m flags for the whole file: the headers' inline functions and the
// standard library are then compiled for the baseline wherever they are
// emitted out of line (one copy for all, so the linker can never hand a
// baseline caller an AVX-512 copy of them), and still inline into the kernels,
// where they take the kernels' instructions. No include guard: every kernel
// source includes it once.
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
#if !defined(__GNUC__) || defined(__clang__)
#error "the AVX2 and AVX-512 kernel copies need GCC's target pragmas (CMakeLists.txt builds them only with GCC)"
#endif
#pragma GCC push_options
#if defined(FFMIP_ISA_AVX512)
#pragma GCC target("avx,avx2,bmi,bmi2,f16c,fma,lzcnt,movbe,popcnt,avx512f,avx512bw,avx512cd,avx512dq,avx512vl")
#else
#pragma GCC target("avx,avx2,bmi,bmi2,f16c,fma,lzcnt,movbe,popcnt")
#endif
#endif
