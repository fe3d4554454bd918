# The install, tested: `cmake --install` of this build into a fresh prefix, then a small
# C++ project (consumer/) configured against that prefix with find_package(kitepower),
# built and run; its result must be the installed kite program's, and (with the Python
# package) the installed kitepower must import from the prefix and agree too.
set(kite_consumer_flags "${CMAKE_CXX_FLAGS}")
if(CMAKE_BUILD_TYPE)
  string(TOUPPER "${CMAKE_BUILD_TYPE}" kite_build_type)
  string(APPEND kite_consumer_flags " ${CMAKE_CXX_FLAGS_${kite_build_type}}")
endif()
set(kite_python_dir "")
if(KITE_PYTHON)
  set(kite_python_dir ${KITE_PYTHON_INSTALL_DIR})
endif()
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}
    -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    "-DCXX_FLAGS=${kite_consumer_flags}"
    -DPYTHON=${KITE_PYTHON_EXECUTABLE}
    -DPYTHON_DIR=${kite_python_dir}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 300 RUN_SERIAL FALSE)
