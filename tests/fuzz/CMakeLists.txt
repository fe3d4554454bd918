# libFuzzer targets (clang 14): configure with the `fuzz` preset, which instruments every
# target with -fsanitize=fuzzer-no-link,address,undefined; `make fuzz` builds and runs them.
foreach(target params study)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE kite::core kite::sweep kite::warnings)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()

# A whole evaluation is arithmetic on fixed-size state with no allocation in the loop
# (but for the orbit method's log of a cycle's steps, a vector that grows only when a
# cycle is longer than any before it): UBSan is what matters there, and AddressSanitizer
# would slow a stiff design's march several times past the one-second limit. So this
# target compiles the core itself, with UBSan but without ASan (the parsers above, and
# the whole test suite in `make test-asan`, keep ASan).
get_target_property(kite_core_sources kite_core SOURCES)
list(TRANSFORM kite_core_sources PREPEND ${PROJECT_SOURCE_DIR}/core/)
add_executable(fuzz_simulate fuzz_simulate.cpp ${kite_core_sources})
target_include_directories(fuzz_simulate PRIVATE ${PROJECT_SOURCE_DIR}/core/include)
target_link_libraries(fuzz_simulate PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json kite::warnings)
target_compile_options(fuzz_simulate PRIVATE -fno-sanitize=address)
target_link_options(fuzz_simulate PRIVATE -fsanitize=fuzzer)
