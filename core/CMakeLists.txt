add_library(dem_core
  cell_grid.cpp
  forwarded_results.cpp
  health.cpp
  measurements.cpp
  pair_list.cpp
  pair_list_refresh.cpp
  parallel.cpp
  particle_store.cpp
  region.cpp
  state_stream.cpp
  system.cpp
  system_state.cpp
  wall_contact_list.cpp
  walls.cpp)
target_include_directories(dem_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dem_core PUBLIC dem_flags Eigen3::Eigen OpenMP::OpenMP_CXX)
