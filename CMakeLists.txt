cmake_minimum_required(VERSION 3.25)
project(kitepower VERSION 0.2.0 DESCRIPTION "Kite-powered rocking-arm system simulator" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# A static library's objects compile without waiting for the libraries it links (it links
# nothing itself), so core/src/simulate.cpp, the longest file, is not alone on the machine
# while the sweep and optimize layers wait.
set(CMAKE_OPTIMIZE_DEPENDENCIES ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(KITE_BUILD_TESTS "Build the Catch2 test suite" ON)
option(KITE_BUILD_FUZZERS "Build the libFuzzer targets (clang; see the fuzz preset)" OFF)
option(KITE_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
# MPI for `mpirun -n N kite sweep` (Debian's libopenmpi-dev), used when found; without it
# kite builds as before. The asan preset turns it off: Open MPI keeps memory it never
# frees, which LeakSanitizer would report.
option(KITE_WITH_MPI "Build kite sweep with MPI when an MPI library is found" ON)
# The Python package kitepower (pybind11; python/). The asan preset turns it off: an
# extension built with AddressSanitizer only loads into an interpreter started with
# libasan preloaded (LD_PRELOAD), and then ASan reports the interpreter's own leaks, so
# the Python tests run in the normal build only.
option(KITE_PYTHON "Build the Python package kitepower (needs pybind11-dev, python3-dev, python3-numpy)" ON)
# The kite program's command files and the test files compile as a few unity sources
# (CMake's UNITY_BUILD, a handful of files per translation unit): each file instantiates
# and optimises the same CLI11, nlohmann-json and Catch2 templates, so a batch does that
# work once for several files (docs/performance.md, "CI's wall time"). OFF compiles each
# file on its own, which also checks that each includes what it uses.
option(KITE_UNITY_BUILD "Compile the kite program's and the tests' sources in unity batches" ON)
# Install directories (bin, lib, include) for the install() rules of each component.
include(GNUInstallDirs)

# Dependencies: Debian packages only (see the Makefile's install step).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(OpenMP REQUIRED)
# NLopt. Debian installs two builds with config files of the same name: the plain C one
# (NLopt::nlopt) and, from libnlopt-cxx-dev, the one with the C++ algorithms (GN_AGS, StoGO)
# as libnlopt_cxx. Prefer the latter whichever config file CMake finds.
find_package(NLopt 2.7 REQUIRED CONFIG)
if(TARGET NLopt::nlopt_cxx)
  set(KITE_NLOPT_TARGET NLopt::nlopt_cxx)
else()
  find_library(KITE_NLOPT_CXX_LIBRARY nlopt_cxx)
  if(KITE_NLOPT_CXX_LIBRARY)
    set(KITE_NLOPT_TARGET ${KITE_NLOPT_CXX_LIBRARY})
  else()
    set(KITE_NLOPT_TARGET NLopt::nlopt)
  endif()
endif()

# Warnings for the project's own targets.
add_library(kite_warnings INTERFACE)
add_library(kite::warnings ALIAS kite_warnings)
target_compile_options(kite_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion
  $<$<BOOL:${KITE_WARNINGS_AS_ERRORS}>:-Werror>)

add_subdirectory(core)
add_subdirectory(sweep)
add_subdirectory(optimize)
add_subdirectory(studies)
if(KITE_UNITY_BUILD)
  # Two batches of the command files, one for each core of a small machine; aep_cmd.cpp
  # compiles on its own, as its helper fmt() has the name of power_curve_cmd.cpp's.
  set_target_properties(kite PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
  set_source_files_properties(studies/cli/aep_cmd.cpp TARGET_DIRECTORY kite PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
endif()
if(KITE_PYTHON)
  add_subdirectory(python)
endif()

# `cmake --install build --prefix P` (and `make install`): the kite program, the core,
# sweep and optimize libraries with their headers, and a CMake package:
#   find_package(kitepower) -> kitepower::core, kitepower::sweep, kitepower::optimize
install(TARGETS kite RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS kite_warnings EXPORT kitepowerTargets)
set_target_properties(kite_warnings PROPERTIES EXPORT_NAME warnings)
set(KITE_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/kitepower)
install(EXPORT kitepowerTargets NAMESPACE kitepower:: DESTINATION ${KITE_CMAKE_INSTALL_DIR})
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/kitepowerConfig.cmake.in ${PROJECT_BINARY_DIR}/kitepowerConfig.cmake
  INSTALL_DESTINATION ${KITE_CMAKE_INSTALL_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/kitepowerConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/kitepowerConfig.cmake ${PROJECT_BINARY_DIR}/kitepowerConfigVersion.cmake
  DESTINATION ${KITE_CMAKE_INSTALL_DIR})

if(KITE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(tests/install)
  if(KITE_PYTHON)
    add_subdirectory(tests/python)
  endif()
  # The longest tests start first under `ctest -j` (tests/ctest_costs.cmake): included in
  # the last test directory, where the tests of the directories before it are defined.
  if(KITE_PYTHON)
    set(kite_last_test_dir tests/python)
  else()
    set(kite_last_test_dir tests/install)
  endif()
  set_property(DIRECTORY ${kite_last_test_dir} APPEND PROPERTY TEST_INCLUDE_FILES
    ${PROJECT_SOURCE_DIR}/tests/ctest_costs.cmake)
endif()
if(KITE_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
