find_package(Catch2 2.13 REQUIRED)
include(Catch)

add_library(kite_test_main OBJECT test_main.cpp)
target_link_libraries(kite_test_main PUBLIC Catch2::Catch2)

add_executable(kite_tests
  test_params.cpp
  test_model.cpp
  test_fastmath.cpp
  test_simulate.cpp
  test_cli.cpp
  test_sweep.cpp
  test_robustness.cpp
  test_optimize.cpp
  test_orbit.cpp
  test_properties.cpp
  test_transient.cpp
  test_tether.cpp
  test_repository.cpp
  test_scale.cpp
  test_site.cpp
  test_site_cli.cpp
  test_polar.cpp)
target_link_libraries(kite_tests PRIVATE kite_test_main kite::core kite::sweep kite::optimize Catch2::Catch2
  kite::warnings)
target_compile_definitions(kite_tests PRIVATE
  KITE_EXE="$<TARGET_FILE:kite>"
  KITE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(kite_tests kite)
catch_discover_tests(kite_tests)

# MPI runs of kite sweep (three ranks on any machine), only in builds with MPI: the asan
# preset builds without it (Open MPI keeps memory it never frees).
if(KITE_HAVE_MPI)
  add_test(NAME mpi_sweep COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi.sh $<TARGET_FILE:kite> ${MPIEXEC_EXECUTABLE})
  set_tests_properties(mpi_sweep PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
endif()
