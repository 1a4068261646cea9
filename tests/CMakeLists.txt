find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(core_tests
  test_checkpoint_state.cpp
  test_contact_law.cpp
  test_determinism.cpp
  test_displacement_watch.cpp
  test_golden.cpp
  test_integration.cpp
  test_measurements.cpp
  test_neighbours.cpp
  test_pair_refresh.cpp
  test_particles.cpp
  test_slot_sums.cpp
  test_step_wave.cpp
  test_walls.cpp)
target_link_libraries(core_tests PRIVATE dem_core GTest::gtest_main)

add_executable(protocol_tests
  test_progress.cpp
  test_simple_shear.cpp
  test_specimen.cpp)
target_link_libraries(protocol_tests PRIVATE dem_protocols GTest::gtest_main)

# The HDF5 results file; it also runs scripts/read_result.py on a file it wrote.
add_executable(results_tests test_results_file.cpp)
target_link_libraries(results_tests PRIVATE dem_protocols dem_hdf5 GTest::gtest_main)
target_compile_definitions(results_tests PRIVATE DEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# `dem run` end to end (the built binary, killed and resumed).
add_executable(run_tests test_run_resume.cpp)
target_link_libraries(run_tests PRIVATE dem_protocols GTest::gtest_main)
target_compile_definitions(run_tests PRIVATE DEM_BINARY="$<TARGET_FILE:dem>"
                                             DEM_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(run_tests dem)
gtest_discover_tests(run_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# `dem run`'s porosity control on a quick specimen and the quick cases of
# cases/quick/: a few minutes, label "slow". The slow tests carry a high COST
# so that a fresh ctest (no timings yet) starts them first and -j2 overlaps them.
add_executable(run_slow_tests test_run_porosity.cpp)
target_link_libraries(run_slow_tests PRIVATE dem_protocols GTest::gtest_main)
target_compile_definitions(run_slow_tests PRIVATE DEM_BINARY="$<TARGET_FILE:dem>"
                                                  DEM_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}"
                                                  DEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(run_slow_tests dem)
gtest_discover_tests(run_slow_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 1800 LABELS slow COST 1000 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# Whole lab tests on quick specimens: a minute of simulation, so they carry the
# label "slow" and run only in the Release pass of scripts/test.
add_executable(protocol_slow_tests
  test_simple_shear_slow.cpp
  test_triaxial.cpp)
target_link_libraries(protocol_slow_tests PRIVATE dem_protocols GTest::gtest_main)
# Passive waiting: ctest runs tests side by side, and spinning OpenMP threads
# on an oversubscribed 2-core machine slow each other down a hundredfold.
foreach(suite core_tests protocol_tests results_tests)
  gtest_discover_tests(${suite} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
endforeach()
gtest_discover_tests(protocol_slow_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 1800 LABELS slow COST 1000 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# `dem sweep`: expansion and refusals, and whole sweeps of a tiny case through
# the built binary (killed and resumed, and under GNU parallel when installed).
add_executable(sweep_tests test_sweep.cpp)
target_link_libraries(sweep_tests PRIVATE dem_protocols dem_hdf5 GTest::gtest_main)
target_compile_definitions(sweep_tests PRIVATE DEM_BINARY="$<TARGET_FILE:dem>"
                                               DEM_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(sweep_tests dem)
gtest_discover_tests(sweep_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# Units, case files and the `dem` command line's refusals (runs the built binary).
add_executable(case_tests test_units.cpp test_case_file.cpp)
target_link_libraries(case_tests PRIVATE dem_protocols GTest::gtest_main)
target_compile_definitions(case_tests PRIVATE DEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DEM_BINARY="$<TARGET_FILE:dem>"
                                              DEM_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(case_tests dem)
gtest_discover_tests(case_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# The perf gate's reader of callgrind profiles (scripts/callgrind-calls), on a
# profile it carries: names, compressed ids, steady-state rates, the check.
add_test(NAME callgrind_calls_self_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/callgrind-calls --self-test)

# The fuzz entry point over its seed corpus and cases/, under the normal
# compiler: what fuzzing once found stays fixed.
add_executable(case_parser_corpus fuzz_case_parser.cpp)
target_compile_definitions(case_parser_corpus PRIVATE DEM_FUZZ_MAIN)
target_link_libraries(case_parser_corpus PRIVATE dem_protocols)
add_test(NAME case_parser_corpus
         COMMAND case_parser_corpus ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus/case_parser ${PROJECT_SOURCE_DIR}/cases)

# libFuzzer (clang only). The parser alone, without dem_protocols: the engine's
# OpenMP and -march=native flags have no part in it. toml++ is compiled in
# (header-only) rather than taken from the system's shared library, so the
# fuzzer sees its branches and ASan its memory. Its debug asserts are off, as in
# the library the solver links: one fires on inputs it then refuses cleanly
# ("[@x]" as a table header), and NDEBUG would turn them into clang assumptions.
if(DEM_FUZZ)
  find_package(tomlplusplus REQUIRED)
  get_target_property(dem_toml_includes tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
  set(dem_fuzz_flags -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -UNDEBUG)
  add_library(dem_case_parser_fuzz STATIC ${PROJECT_SOURCE_DIR}/protocols/units.cpp
                                          ${PROJECT_SOURCE_DIR}/protocols/case_keys.cpp
                                          ${PROJECT_SOURCE_DIR}/protocols/case_file.cpp)
  target_include_directories(dem_case_parser_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/protocols)
  target_include_directories(dem_case_parser_fuzz SYSTEM PRIVATE ${dem_toml_includes})
  target_compile_definitions(dem_case_parser_fuzz PRIVATE TOML_HEADER_ONLY=1)
  # A function-like macro: CMake drops those from compile definitions.
  target_compile_options(dem_case_parser_fuzz PRIVATE ${dem_fuzz_flags} -fsanitize=fuzzer-no-link
                                                      "-DTOML_ASSERT(expr)=((void)0)")
  add_executable(fuzz_case_parser fuzz_case_parser.cpp)
  target_compile_options(fuzz_case_parser PRIVATE ${dem_fuzz_flags} -fsanitize=fuzzer)
  target_link_options(fuzz_case_parser PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_case_parser PRIVATE dem_case_parser_fuzz)
endif()
