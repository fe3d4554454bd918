# The sweep engine: study files, parallel evaluation (OpenMP), checkpoints and result
# grids. It knows the core only through "parameters in, result out" and the registry.
# The study-file reader, the batch helpers (one evaluation's failure policy, the parallel
# loop over slots) and the grid writer are shared with the optimisation layer.
add_library(kite_sweep
  src/reader.cpp
  src/batch.cpp
  src/grid.cpp
  src/study.cpp
  src/sweep.cpp)
add_library(kite::sweep ALIAS kite_sweep)
target_include_directories(kite_sweep PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kite_sweep
  PUBLIC kite::core
  PRIVATE OpenMP::OpenMP_CXX kite::warnings)

# Installed as kitepower::sweep (find_package(kitepower)), position-independent like the core.
set_target_properties(kite_sweep PROPERTIES EXPORT_NAME sweep POSITION_INDEPENDENT_CODE ON)
set_property(TARGET kite_sweep PROPERTY INTERFACE_INCLUDE_DIRECTORIES
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
install(TARGETS kite_sweep EXPORT kitepowerTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/kite DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
