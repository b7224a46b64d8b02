// Closes what isa_begin.h opened.
#if defined(FFMIP_ISA_AVX2) || defined(FFMIP_ISA_AVX512)
#pragma GCC pop_options
#endif
