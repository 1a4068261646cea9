# Lab-test drivers, the benchmark case and the `dem` command line (issues 3, 4, 5).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tomlplusplus REQUIRED)
# FindHDF5 checks its C component with a C compile, so C must be enabled.
enable_language(C)
find_package(HDF5 REQUIRED COMPONENTS C)

add_library(dem_protocols
  apparatus.cpp
  bench_case.cpp
  bench_run.cpp
  build_info.cpp
  case_file.cpp
  case_keys.cpp
  case_run.cpp
  folder_lock.cpp
  specimen_store.cpp
  case_setup.cpp
  loading_rate.cpp
  packing_file.cpp
  progress.cpp
  results_file.cpp
  size_distribution.cpp
  simple_shear.cpp
  specimen.cpp
  stop_request.cpp
  point_process.cpp
  sweep_file.cpp
  sweep_jobs.cpp
  sweep_run.cpp
  triaxial.cpp
  units.cpp)
target_include_directories(dem_protocols PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dem_protocols PUBLIC dem_core nlohmann_json::nlohmann_json)
# results_file.h is free of HDF5; code that uses hdf5_handles.h links dem_hdf5
# (a plain target, seen from every folder, unlike the imported HDF5::HDF5).
target_link_libraries(dem_protocols PRIVATE HDF5::HDF5 tomlplusplus::tomlplusplus)
add_library(dem_hdf5 INTERFACE)
target_link_libraries(dem_hdf5 INTERFACE HDF5::HDF5)

# Only build_info.cpp sees the build description, so a new commit recompiles one file.
get_target_property(dem_flag_options dem_flags INTERFACE_COMPILE_OPTIONS)
list(JOIN dem_flag_options " " dem_flag_options)
string(STRIP "${DEM_BUILD_FLAGS} ${dem_flag_options}" dem_build_flags_stripped)
set(dem_git_commit_header ${CMAKE_CURRENT_BINARY_DIR}/generated/git_commit.h)
add_custom_target(dem_git_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${dem_git_commit_header}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/git_commit.cmake
  BYPRODUCTS ${dem_git_commit_header}
  COMMENT "Reading the git commit")
add_dependencies(dem_protocols dem_git_commit)
target_include_directories(dem_protocols PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
set_source_files_properties(build_info.cpp PROPERTIES COMPILE_DEFINITIONS
  "DEM_BUILD_FLAGS=\"${dem_build_flags_stripped}\";DEM_COMPILER=\"${CMAKE_CXX_COMPILER_ID}-${CMAKE_CXX_COMPILER_VERSION}\"")

add_executable(dem
  cli_bench.cpp
  cli_run.cpp
  cli_sweep.cpp
  dem_main.cpp)
target_link_libraries(dem PRIVATE dem_protocols CLI11::CLI11)
