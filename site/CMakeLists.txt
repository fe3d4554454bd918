# Power curves and annual energy: the optimal power curve over wind speeds (each speed an
# optimisation, warm-started from its neighbour's) and the annual energy of a power curve
# under a wind-speed distribution. It builds on the optimisation layer and writes the
# sweep layer's result grid.
add_library(kite_site
  src/power_curve.cpp
  src/aep.cpp)
add_library(kite::site ALIAS kite_site)
target_include_directories(kite_site PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kite_site
  PUBLIC kite::core kite::sweep kite::optimize
  PRIVATE OpenMP::OpenMP_CXX kite::warnings)
