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
