cmake_minimum_required(VERSION 3.18)
project(ffmip LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# FFMIP_DEBUG_CHECKS compiles in check.h's FFMIP_DCHECKs (invariants the core
# relies on); FFMIP_SANITIZE builds for AddressSanitizer and
# UndefinedBehaviorSanitizer with those checks, for `./run sanitize`.
option(FFMIP_DEBUG_CHECKS "Compile in the core's FFMIP_DCHECK invariant checks" OFF)
option(FFMIP_SANITIZE "Build with AddressSanitizer, UBSan and the debug checks" OFF)
if(FFMIP_SANITIZE)
  set(FFMIP_DEBUG_CHECKS ON)
  # No link-time optimisation (it would optimise the instrumented code again
  # at the link's -O3); build it as RelWithDebInfo, which pybind11 leaves
  # unstripped, so that the sanitizers' reports name files and lines.
  set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
endif()

find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
find_package(Threads REQUIRED)

# What every object of _native is compiled with.
add_library(ffmip_flags INTERFACE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # No fused multiply-add contraction: table weights and their checksums must
  # come out the same on every compiler and CPU, and each kernel copy the same
  # bits as the baseline's (isa.h).
  target_compile_options(ffmip_flags INTERFACE -O3 -ffp-contract=off -Wall -Wextra)
endif()
if(FFMIP_DEBUG_CHECKS)
  target_compile_definitions(ffmip_flags INTERFACE FFMIP_DEBUG_CHECKS)
endif()

# The filter kernels, compiled once per instruction set into namespaces of
# their own (addon/native/isa.h): the baseline everywhere, and on x86-64 with
# GCC the AVX2 and AVX-512 copies, which isa_begin.h's target pragmas enable.
set(FFMIP_KERNEL_SOURCES
  addon/native/filter.cpp
  addon/native/footprint_assembly.cpp
  addon/native/ffm_plan.cpp addon/native/ffm_window.cpp addon/native/ffm_collapsed.cpp
  addon/native/ffm_adaptive.cpp addon/native/ffm_exact.cpp
  addon/native/ewa.cpp
  addon/native/reference.cpp)
# FFMIP_KERNEL_ISAS limits the copies (baseline always), for a quicker build
# while working on one; what ships holds all three.
set(FFMIP_ISAS baseline)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(FFMIP_KERNEL_ISAS "avx2;avx512" CACHE STRING "Kernel copies beside the baseline: avx2, avx512")
  foreach(isa IN LISTS FFMIP_KERNEL_ISAS)
    if(NOT isa MATCHES "^(avx2|avx512)$")
      message(FATAL_ERROR "FFMIP_KERNEL_ISAS: no kernel copy '${isa}' (avx2, avx512)")
    endif()
    list(APPEND FFMIP_ISAS ${isa})
    string(TOUPPER ${isa} ISA)
    target_compile_definitions(ffmip_flags INTERFACE FFMIP_HAVE_${ISA})
  endforeach()
endif()

pybind11_add_module(_native
  addon/native/bindings.cpp
  addon/native/isa.cpp addon/native/dispatch.cpp
  addon/native/mipmap.cpp
  addon/native/tables.cpp
  addon/native/parallel.cpp
  addon/native/raster.cpp addon/native/raster_bindings.cpp)
foreach(isa IN LISTS FFMIP_ISAS)
  add_library(ffmip_kernels_${isa} OBJECT ${FFMIP_KERNEL_SOURCES})
  set_target_properties(ffmip_kernels_${isa} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  string(TOUPPER ${isa} ISA)
  target_compile_definitions(ffmip_kernels_${isa} PRIVATE FFMIP_ISA_NS=${isa} FFMIP_ISA_${ISA})
  # -fno-trapping-math lets floor and conversions vectorize (it changes no
  # value, only which FP exception flags may be raised, which nothing reads);
  # -Wno-psabi: simd.h's inline helpers pass vectors wider than the baseline's.
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(ffmip_kernels_${isa} PRIVATE -fno-trapping-math -Wno-psabi)
  endif()
  # pybind11's module flags (visibility, LTO) and ffmip_flags' apply to the copies too.
  target_link_libraries(ffmip_kernels_${isa} PRIVATE pybind11::module ffmip_flags)
  target_sources(_native PRIVATE $<TARGET_OBJECTS:ffmip_kernels_${isa}>)
endforeach()
target_link_libraries(_native PRIVATE Threads::Threads ffmip_flags)
if(FFMIP_SANITIZE)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    message(FATAL_ERROR "FFMIP_SANITIZE needs GCC or Clang")
  endif()
  # After the -O3 above: the last -O wins. No recovery, so that the first
  # undefined behaviour fails the run.
  set(FFMIP_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
      -fno-omit-frame-pointer -O1 -g)
  target_compile_options(ffmip_flags INTERFACE ${FFMIP_SANITIZE_FLAGS})
  target_link_options(_native PRIVATE -fsanitize=address,undefined)
endif()
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # x86-64-v2 (SSE4.2, the floor/round instructions): what Blender 4.2+ needs
  # anyway. The wider kernel copies add their sets by pragma, not here.
  target_compile_options(ffmip_flags INTERFACE -march=x86-64-v2)
endif()

# The bpy-free package ffmip is the addon/ folder's Python files plus _native
# (and the OpenImageIO peer's harness source, which the report compiles);
# the Blender extension's stub and manifest are staged by tools/package.py.
install(TARGETS _native DESTINATION ffmip)
install(DIRECTORY addon/ DESTINATION ffmip
  FILES_MATCHING PATTERN "*.py" PATTERN "*.toml" PATTERN "oiio_texture.cpp"
  PATTERN "native" EXCLUDE PATTERN "__pycache__" EXCLUDE
  PATTERN "extension" EXCLUDE PATTERN "blender_manifest.toml" EXCLUDE)
