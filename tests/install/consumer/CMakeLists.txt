# A C++ project that uses an installed kitepower: find_package and the imported targets.
cmake_minimum_required(VERSION 3.25)
project(kite_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(kitepower 0.2 REQUIRED)
add_executable(kite_consumer main.cpp)
target_link_libraries(kite_consumer PRIVATE kitepower::core kitepower::sweep kitepower::optimize)
