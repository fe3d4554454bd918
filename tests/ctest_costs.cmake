# Included by ctest (TEST_INCLUDE_FILES of the last test directory, after every test is
# defined): the longest tests, with their cost, so that `ctest -j N` starts them first and
# no core waits at the end on a long test started late. Without it, a clean build (no
# Testing/Temporary/CTestCostData.txt yet) runs the tests in the order they are defined,
# which left the longest ones (the README's tour, the install test) to the end. A name
# that is not defined in a build (the tour under the sanitizers, mpi_sweep without MPI) is
# ignored. The costs are seconds of the normal build; ctest replaces them with its own
# measurements after the first run. docs/performance.md, "CI's wall time".
foreach(kite_cost
    "mpi_sweep=1000"
    "The README's tour runs as written=52"
    "Invariants over 300 seeded random designs (100 under the sanitizers) where the march agrees with the orbit method=40"
    "install_consumer=38"
    "SIGINT and SIGTERM stop a sweep cleanly with its checkpoint and a message on how to resume=17"
    "A sweep killed with SIGKILL at a random moment, then resumed, gives the uninterrupted grid=17"
    "With four variables and tension_min_N >= 0 the optimum is feasible and beats 300 random points=8"
    "kite bench orbit prints its table and a one-line summary=6"
    "The orbit method agrees with the converged method on a dozen varied points=5"
    "The grid is the same on 1 and 2 threads=5"
    "kite sweep writes the grid and CSV, resumes, and rejects bad study files with exit status 2=4"
    "A sweep stopped part way and resumed gives the uninterrupted grid=4")
  string(FIND "${kite_cost}" "=" kite_at REVERSE)
  string(SUBSTRING "${kite_cost}" 0 ${kite_at} kite_name)
  math(EXPR kite_at "${kite_at} + 1")
  string(SUBSTRING "${kite_cost}" ${kite_at} -1 kite_seconds)
  set_tests_properties("${kite_name}" PROPERTIES COST ${kite_seconds})
endforeach()
