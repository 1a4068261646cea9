# Google Benchmark suite (issue 3): the race configuration, its passes, a size sweep, and the lab apparatus.
find_package(benchmark REQUIRED)

add_executable(dem_bench
  bench_apparatus.cpp
  bench_machine.cpp
  bench_main.cpp
  bench_passes.cpp
  bench_size_ratio.cpp
  bench_forwarding.cpp
  bench_rings.cpp
  bench_step.cpp
  bench_support.cpp
  bench_sweep.cpp
  tiled_packing.cpp)
target_compile_definitions(dem_bench PRIVATE DEM_BENCH_PACKINGS="${CMAKE_CURRENT_SOURCE_DIR}/packings")
target_link_libraries(dem_bench PRIVATE benchmark::benchmark dem_protocols dem_core)
