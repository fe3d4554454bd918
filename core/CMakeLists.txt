# The simulation core: parameters, the model's equations, the integrator with events,
# the periodic-orbit search and the metrics. It knows nothing of sweeps or optimisers.
add_library(kite_core
  src/params.cpp
  src/simulate.cpp
  src/transient.cpp
  src/io.cpp
  src/polar.cpp)
add_library(kite::core ALIAS kite_core)
target_include_directories(kite_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kite_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE kite::warnings)
# The version header, generated from project(VERSION) into the build tree.
configure_file(include/kite/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/kite/version.hpp @ONLY)
target_include_directories(kite_core PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/include)

# Installed as kitepower::core (find_package(kitepower)): position-independent, so the
# Python extension links the same library the kite program does; headers under include/.
set_target_properties(kite_core PROPERTIES EXPORT_NAME core POSITION_INDEPENDENT_CODE ON)
set_property(TARGET kite_core PROPERTY INTERFACE_INCLUDE_DIRECTORIES
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:include>)
install(TARGETS kite_core EXPORT kitepowerTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/kite DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/kite/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/kite)
