# The simulation core: parameters, the model's equations, the integrator with events,
# the periodic-orbit search and the metrics. It knows nothing of sweeps or optimisers.
add_library(kite_core
  src/params.cpp
  src/simulate.cpp
  src/transient.cpp
  src/io.cpp)
add_library(kite::core ALIAS kite_core)
target_include_directories(kite_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kite_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE kite::warnings)
# The version header, generated from project(VERSION) into the build tree.
configure_file(include/kite/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/kite/version.hpp @ONLY)
target_include_directories(kite_core PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/include)
