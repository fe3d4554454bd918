# The `kite` program, built at build/kite. One source file per command.
add_executable(kite
  cli/main.cpp
  cli/params_cmd.cpp
  cli/simulate_cmd.cpp
  cli/sweep_cmd.cpp
  cli/optimize_cmd.cpp
  cli/transient_cmd.cpp
  cli/bench_cmd.cpp
  cli/study_run.cpp
  cli/merge_cmd.cpp
  cli/sensitivity_cmd.cpp
  cli/power_curve_cmd.cpp
  cli/aep_cmd.cpp)
target_link_libraries(kite PRIVATE kite::core kite::sweep kite::optimize CLI11::CLI11 OpenMP::OpenMP_CXX kite::warnings)
set_target_properties(kite PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
