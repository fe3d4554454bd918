# The Python package `kitepower`: a pybind11 extension (kitepower._core) over the core,
# sweep and optimize libraries, and the pure-Python layer around it (python/kitepower).
# The build tree holds an importable copy in build/python:
#   PYTHONPATH=build/python /usr/bin/python3 -c "import kitepower"
# Debian's /usr/bin/python3 is the interpreter by default (another python3 first on PATH
# may lack NumPy); -DPython_EXECUTABLE=... picks another one.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 REQUIRED CONFIG)

set(KITE_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/kitepower)
pybind11_add_module(kitepower_core MODULE src/module.cpp)
set_target_properties(kitepower_core PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${KITE_PYTHON_PACKAGE_DIR})
target_link_libraries(kitepower_core PRIVATE kite::core kite::sweep kite::optimize kite::warnings)

# The pure-Python files, copied beside the extension at build time.
set(KITE_PYTHON_SOURCES __init__.py _grid.py)
set(kite_python_copies)
foreach(f IN LISTS KITE_PYTHON_SOURCES)
  add_custom_command(OUTPUT ${KITE_PYTHON_PACKAGE_DIR}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/kitepower/${f}
            ${KITE_PYTHON_PACKAGE_DIR}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kitepower/${f}
    COMMENT "Copying kitepower/${f}")
  list(APPEND kite_python_copies ${KITE_PYTHON_PACKAGE_DIR}/${f})
endforeach()
add_custom_target(kitepower_python ALL DEPENDS ${kite_python_copies})
add_dependencies(kitepower_core kitepower_python)

# Where the installed package goes, relative to the install prefix: the directory the
# interpreter's default scheme searches under that prefix. On Debian that scheme is
# posix_local (/usr/local/lib/python3.X/dist-packages), so the path is taken relative to
# PREFIX/local there: `cmake --install build --prefix /usr/local` lands on Debian's
# sys.path, and any other prefix P gives P/lib/python3.X/dist-packages (for PYTHONPATH).
if(NOT DEFINED KITE_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python_EXECUTABLE} -c
      "import os, sysconfig; s = sysconfig.get_default_scheme(); v = {'base': '/B', 'platbase': '/B'}; print(os.path.relpath(sysconfig.get_path('platlib', s, vars=v), '/B/local' if s == 'posix_local' else '/B'))"
    OUTPUT_VARIABLE kite_python_dir OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE kite_python_rc)
  if(NOT kite_python_rc EQUAL 0 OR kite_python_dir STREQUAL "")
    set(kite_python_dir lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages)
  endif()
  set(KITE_PYTHON_INSTALL_DIR ${kite_python_dir} CACHE STRING
    "Install directory of the Python package kitepower, relative to the prefix")
endif()
install(TARGETS kitepower_core LIBRARY DESTINATION ${KITE_PYTHON_INSTALL_DIR}/kitepower COMPONENT python)
list(TRANSFORM KITE_PYTHON_SOURCES PREPEND kitepower/ OUTPUT_VARIABLE kite_python_files)
install(FILES ${kite_python_files} DESTINATION ${KITE_PYTHON_INSTALL_DIR}/kitepower COMPONENT python)
# The interpreter, for the tests (tests/python, tests/install).
set(KITE_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "The Python interpreter kitepower is built for")
