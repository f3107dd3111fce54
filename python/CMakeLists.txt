# The Python package `wingflock`: the extension module _core and the package's Python files,
# put together in ${CMAKE_BINARY_DIR}/python/wingflock.
#
# Debian's python3 is the interpreter whose numpy, pandas and pytest scripts/install-deps
# installs; a Python found first on PATH (pyenv, a virtual environment) may lack them. Give
# -DPython_EXECUTABLE=... to build for another one.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG)
endif()
if(NOT (Python_FOUND AND pybind11_FOUND))
  if(WINGFLOCK_PYTHON STREQUAL "ON")
    message(FATAL_ERROR "WINGFLOCK_PYTHON=ON needs Python's headers and pybind11: run "
                        "scripts/install-deps")
  endif()
  message(STATUS "Python package not built (needs python3-dev and pybind11-dev: run "
                 "scripts/install-deps)")
  return()
endif()

set(package_dir ${CMAKE_BINARY_DIR}/python/wingflock)
pybind11_add_module(wingflock_python src/core.cpp)
set_target_properties(wingflock_python PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${package_dir})
target_compile_options(wingflock_python PRIVATE ${WINGFLOCK_WARNINGS})
target_link_libraries(wingflock_python PRIVATE wingflock::wingflock)
# The static library goes into a shared object (it is position-independent: CMakeLists.txt).

file(GLOB package_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/wingflock/*)
set(copied)
foreach(file ${package_files})
  get_filename_component(name ${file} NAME)
  add_custom_command(OUTPUT ${package_dir}/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${file} ${package_dir}/${name}
                     DEPENDS ${file} VERBATIM)
  list(APPEND copied ${package_dir}/${name})
endforeach()
add_custom_target(wingflock_python_files ALL DEPENDS ${copied})
add_dependencies(wingflock_python wingflock_python_files)

# The package's tests (pytest), on the package as built, in the suite with the C++ tests.
if(WINGFLOCK_BUILD_TESTS)
  add_test(NAME Python.Package
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(Python.Package PROPERTIES
    ENVIRONMENT PYTHONPATH=${CMAKE_BINARY_DIR}/python
    TIMEOUT 900)
endif()
