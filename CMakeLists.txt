cmake_minimum_required(VERSION 3.18)
project(ffmip LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
find_package(Threads REQUIRED)

pybind11_add_module(_native
  addon/native/bindings.cpp
  addon/native/mipmap.cpp
  addon/native/tables.cpp
  addon/native/filter.cpp
  addon/native/parallel.cpp
  addon/native/footprint_assembly.cpp
  addon/native/ffm.cpp
  addon/native/ewa.cpp
  addon/native/reference.cpp
  addon/native/raster.cpp addon/native/raster_bindings.cpp)
target_link_libraries(_native PRIVATE Threads::Threads)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # No fused multiply-add contraction: table weights and their checksums must
  # come out the same on every compiler and CPU.
  target_compile_options(_native PRIVATE -O3 -ffp-contract=off -Wall -Wextra)
endif()
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # x86-64-v2 (SSE4.2, the floor/round instructions): what Blender 4.2+ needs anyway.
  target_compile_options(_native PRIVATE -march=x86-64-v2)
endif()

# The bpy-free package ffmip is the addon/ folder's Python files plus _native;
# the Blender extension's stub and manifest are staged by tools/package.py.
install(TARGETS _native DESTINATION ffmip)
install(DIRECTORY addon/ DESTINATION ffmip
  FILES_MATCHING PATTERN "*.py" PATTERN "*.toml"
  PATTERN "native" EXCLUDE PATTERN "__pycache__" EXCLUDE
  PATTERN "extension" EXCLUDE PATTERN "blender_manifest.toml" EXCLUDE)
