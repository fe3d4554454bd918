# The `kite` program, built at build/kite.
add_executable(kite cli/main.cpp)
target_link_libraries(kite PRIVATE kite::core CLI11::CLI11 kite::warnings)
set_target_properties(kite PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
