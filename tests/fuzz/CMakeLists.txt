# libFuzzer targets (clang 14): configure with the `fuzz` preset, which instruments every
# target with -fsanitize=fuzzer-no-link,address,undefined; `make fuzz` builds and runs them.
foreach(target params study simulate)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE kite::core kite::sweep kite::warnings)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
