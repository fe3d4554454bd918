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
if(KITE_UNITY_BUILD)
  # Five unity sources of files whose file-scope helpers do not clash (several files
  # define their own kStudy, error_of, write or metric); a file in no group compiles alone.
  set_target_properties(kite_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
  set(kite_test_groups
    "test_params test_simulate test_robustness"
    "test_model test_cli test_tether test_scale"
    "test_fastmath test_sweep test_repository test_site_cli test_polar"
    "test_optimize test_properties test_site"
    "test_orbit test_transient")
  set(kite_group 0)
  foreach(kite_files IN LISTS kite_test_groups)
    separate_arguments(kite_files)
    list(TRANSFORM kite_files APPEND .cpp)
    set_source_files_properties(${kite_files} PROPERTIES UNITY_GROUP tests_${kite_group})
    math(EXPR kite_group "${kite_group} + 1")
  endforeach()
endif()
catch_discover_tests(kite_tests)

# MPI runs of kite sweep (three ranks on any machine), only in builds with MPI: the asan
# preset builds without it (Open MPI keeps memory it never frees).
if(KITE_HAVE_MPI)
  add_test(NAME mpi_sweep COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi.sh $<TARGET_FILE:kite> ${MPIEXEC_EXECUTABLE})
  set_tests_properties(mpi_sweep PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
endif()
