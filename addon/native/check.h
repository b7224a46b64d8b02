// Debug-build checks of the invariants the core relies on, after pbrt-v4's
// DCHECK: FFMIP_DCHECK(condition) is compiled in where FFMIP_DEBUG_CHECKS is
// defined (CMake option FFMIP_DEBUG_CHECKS, on in the sanitizer build) and is
// nothing otherwise, so a release build neither evaluates the condition nor
// changes its code. A failed check prints file:line and the condition to
// stderr and aborts: it marks a bug in the core, never bad input (the
// bindings reject that with exceptions before any filter runs).
#pragma once

#if defined(FFMIP_DEBUG_CHECKS)
#include <cstdio>
#include <cstdlib>

namespace ffmip {

[[noreturn]] inline void check_failed(const char* file, int line, const char* condition) {
    std::fprintf(stderr, "%s:%d: FFMIP_DCHECK failed: %s\n", file, line, condition);
    std::fflush(stderr);
    std::abort();
}

}  // namespace ffmip

#define FFMIP_DCHECK(condition) \
    ((condition) ? static_cast<void>(0) : ::ffmip::check_failed(__FILE__, __LINE__, #condition))
#else
// sizeof keeps the condition compiled (its names checked) but never evaluated.
#define FFMIP_DCHECK(condition) static_cast<void>(sizeof(static_cast<bool>(condition)))
#endif
