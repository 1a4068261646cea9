cmake_minimum_required(VERSION 3.25)
project(dem VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(DEM_NATIVE "Tune for the build machine (-march=native); OFF gives a portable x86-64 build" ON)
# The native build's widest vectors. 512: a Zen 5 runs 512-bit vectors at full
# width and the step got 5-10 % faster with them (docs/performance.md); on CPUs
# without AVX-512 the flag changes nothing.
set(DEM_VECTOR_WIDTH 512 CACHE STRING "Widest vectors the native build prefers, bits (256 or 512)")
option(DEM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DEM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DEM_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(DEM_FUZZ "Build the libFuzzer target of the case parser (clang++ only; scripts/fuzz-case-parser)" OFF)
if(DEM_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "DEM_FUZZ needs clang++ for libFuzzer: configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

find_package(OpenMP REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Flags every target shares. -fno-math-errno lets g++ vectorise loops that call sqrt
# (PERF-NOTES.md); it changes no result, only drops the errno write.
# -fno-trapping-math lets it if-convert a division that a select guards (the
# contact law's slip scale, the pair normal): without it the pair loop stays
# scalar on every CPU without AVX-512 masks (AVX2: a 2.4x slower pair pass on a
# Zen 3, docs/performance.md). Nothing here enables or reads the floating-point
# exception flags. Results stay bitwise the same on 1, 2 or 4 threads (tested);
# against a build without the flag they may differ in the last bits, as with
# any change in what vectorises.
# -Wno-psabi: the 4-double particle records (core/record_math.h) are 32-byte
# vectors, and g++ warns that passing them would change the ABI on a CPU
# without AVX. They never cross a library boundary (inline functions only).
add_library(dem_flags INTERFACE)
target_compile_options(dem_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-psabi -fno-math-errno -fno-trapping-math)
# Eigen's own 2-wide SSE packets inside Vector3d block g++ from vectorising the
# kernels across contacts, which is the vectorisation that pays.
target_compile_definitions(dem_flags INTERFACE EIGEN_DONT_VECTORIZE)
if(DEM_NATIVE)
  target_compile_options(dem_flags INTERFACE -march=native -mprefer-vector-width=${DEM_VECTOR_WIDTH})
endif()
if(DEM_SANITIZE)
  target_compile_options(dem_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(dem_flags INTERFACE -fsanitize=address,undefined)
endif()

# Build description recorded in benchmark contexts and result files (the
# commit is read at every build: protocols/git_commit.cmake).
string(TOUPPER "${CMAKE_BUILD_TYPE}" DEM_BUILD_TYPE_UPPER)
set(DEM_BUILD_FLAGS "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${DEM_BUILD_TYPE_UPPER}} native=${DEM_NATIVE} sanitize=${DEM_SANITIZE}")

add_subdirectory(core)
add_subdirectory(protocols)

if(DEM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DEM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
