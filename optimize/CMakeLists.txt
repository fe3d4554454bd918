# The optimisation layer: decision variables by parameter name, objective, constraints,
# NLopt's global and local algorithms, parallel multi-start. It knows the core only
# through "parameters in, result out" and the parameter registry. It shares the sweep
# layer's study reader, batch helpers and grid writer. With it, the optimal power curve
# over wind speeds (each speed an optimisation, warm-started from its neighbour's) and the
# annual energy of a power curve under a wind-speed distribution.
add_library(kite_optimize
  src/study.cpp
  src/optimize.cpp
  src/output.cpp
  src/power_curve.cpp
  src/aep.cpp)
add_library(kite::optimize ALIAS kite_optimize)
target_include_directories(kite_optimize PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kite_optimize
  PUBLIC kite::core kite::sweep
  PRIVATE ${KITE_NLOPT_TARGET} OpenMP::OpenMP_CXX kite::warnings)

# Installed as kitepower::optimize (find_package(kitepower)), position-independent like the core.
set_target_properties(kite_optimize PROPERTIES EXPORT_NAME optimize POSITION_INDEPENDENT_CODE ON)
set_property(TARGET kite_optimize PROPERTY INTERFACE_INCLUDE_DIRECTORIES
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
install(TARGETS kite_optimize EXPORT kitepowerTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/kite DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
