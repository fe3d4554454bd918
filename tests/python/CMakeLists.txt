# The Python package's tests (pytest, Debian's python3-pytest), one ctest test per file so
# they run in parallel and each is counted. They import kitepower from build/python and run
# the kite program beside it to compare.
set(kite_python_tests api cli_equal errors threads interrupt examples)
foreach(t IN LISTS kite_python_tests)
  add_test(NAME python_${t}
    COMMAND ${KITE_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(python_${t} PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;KITE_EXE=$<TARGET_FILE:kite>;KITE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1"
    TIMEOUT 300)
endforeach()
