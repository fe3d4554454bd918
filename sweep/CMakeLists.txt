# The sweep engine: study files, parallel evaluation (OpenMP), checkpoints and result
# grids. It knows the core only through "parameters in, result out" and the registry.
# The study-file reader, the batch helpers (one evaluation's failure policy, the parallel
# loop over slots) and the grid writer are shared with the optimisation layer.
# Boost.Random's Sobol' sequence (header-only; Debian's libboost-dev).
find_package(Boost 1.74 REQUIRED)
add_library(kite_sweep
  src/reader.cpp
  src/batch.cpp
  src/grid.cpp
  src/design.cpp
  src/study.cpp
  src/sweep.cpp
  src/shard.cpp
  src/sensitivity.cpp
  src/mpi.cpp)
add_library(kite::sweep ALIAS kite_sweep)
target_include_directories(kite_sweep PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kite_sweep
  PUBLIC kite::core
  PRIVATE OpenMP::OpenMP_CXX Boost::headers kite::warnings)

# MPI (optional): only its C API is used, so the C++ bindings are skipped.
set(KITE_HAVE_MPI OFF)
if(KITE_WITH_MPI)
  set(MPI_CXX_SKIP_MPICXX ON)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    set(KITE_HAVE_MPI ON)
    target_link_libraries(kite_sweep PRIVATE MPI::MPI_CXX)
  endif()
endif()
target_compile_definitions(kite_sweep PRIVATE KITE_HAVE_MPI=$<BOOL:${KITE_HAVE_MPI}>)
set(KITE_HAVE_MPI ${KITE_HAVE_MPI} PARENT_SCOPE)
message(STATUS "kite sweep with MPI: ${KITE_HAVE_MPI}")

# Installed as kitepower::sweep (find_package(kitepower)), position-independent like the core.
set_target_properties(kite_sweep PROPERTIES EXPORT_NAME sweep POSITION_INDEPENDENT_CODE ON)
set_property(TARGET kite_sweep PROPERTY INTERFACE_INCLUDE_DIRECTORIES
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
install(TARGETS kite_sweep EXPORT kitepowerTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/kite DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
