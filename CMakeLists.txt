cmake_minimum_required(VERSION 3.25)
project(wingflock VERSION 0.1.0 LANGUAGES CXX)

option(WINGFLOCK_BUILD_TESTS "Build the GoogleTest suite" ON)
option(WINGFLOCK_BUILD_BENCHMARKS "Build the Google Benchmark programs" OFF)
option(WINGFLOCK_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(WINGFLOCK_FUZZ "Build the libFuzzer targets (needs clang; implies the sanitizers)" OFF)
option(WINGFLOCK_OPENMP "Run the per-UAV loops of the step on OpenMP threads" ON)
option(WINGFLOCK_LTO "Optimise across source files at link time (GCC, optimised builds)" ON)
option(WINGFLOCK_JEMALLOC
       "Link the wingflock program and the benchmarks against jemalloc, on transparent huge pages"
       ON)
set(WINGFLOCK_VIEWER AUTO CACHE STRING
    "Build the browser viewer of `wingflock view` (Node.js + viewer/node_modules): AUTO, ON, OFF")
set_property(CACHE WINGFLOCK_VIEWER PROPERTY STRINGS AUTO ON OFF)
set(WINGFLOCK_PYTHON AUTO CACHE STRING
    "Build the Python package `wingflock` (pybind11 and Python's headers): AUTO, ON, OFF")
set_property(CACHE WINGFLOCK_PYTHON PROPERTY STRINGS AUTO ON OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every dependency comes from Debian's packages (see scripts/install-deps).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Spectra 1.0 REQUIRED) # sparse eigen-solver: lambda2 of large swarms
find_package(Boost 1.74 REQUIRED)  # header-only Boost.Math: Student t for the statistics
find_package(Threads REQUIRED)
# Random123 (header-only, no CMake package): the counter-based random streams of src/streams.hpp.
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
# A sweep's results.h5. Debian's pkg-config file gives the serial library alone (FindHDF5
# adds static system libraries that a shared object, the Python package, cannot take).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
# Open MPI for `mpirun ... wingflock sweep`: a plugin the program loads under mpirun only
# (apps/mpi_transport.hpp says why); without it everything else builds as before.
find_package(MPI COMPONENTS CXX)
if(WINGFLOCK_OPENMP)
  find_package(OpenMP REQUIRED)     # GCC's libgomp: the per-UAV loops of the step
else()
  add_compile_options(-Wno-unknown-pragmas)  # the loops then run on one thread
endif()

# Warnings on; no fused multiply-add contraction, so that results are bitwise reproducible
# whatever the optimiser chooses.
set(WINGFLOCK_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion)
add_compile_options(-ffp-contract=off)
if(WINGFLOCK_SANITIZE OR WINGFLOCK_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # The instrumentation makes GCC 12 see uninitialised std::optional members in variants
    # that are initialised (false positives); the sanitizers themselves check the real thing.
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()
if(WINGFLOCK_FUZZ)
  # Coverage instrumentation everywhere, the fuzzer's main only in the fuzz targets.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
# Link-time optimisation: the step's stages call each other across source files (the
# commands call the flocking, avoidance and autopilot laws once per UAV), and GCC inlines them
# only at link time (docs/performance.md: a few per cent off the large swarms' steps, more off
# the paper's); the same bits, since it neither contracts nor reorders
# floating-point operations. Optimised GCC builds without the sanitizers only. Its link-time
# code generation does not see each file's compile options, and GCC 12 then gives two notes
# that the compile steps do not: -Wpsabi on the AVX2 helpers (vehicle.cpp is compiled with
# -Wno-psabi, below), and a -Wstringop-overflow false positive inside std::string's operator+
# (scenario_io.cpp's messages).
if(WINGFLOCK_LTO AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND NOT (WINGFLOCK_SANITIZE OR WINGFLOCK_FUZZ)
   AND CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo|MinSizeRel)$")
  include(CheckIPOSupported)
  check_ipo_supported(RESULT WINGFLOCK_IPO_SUPPORTED OUTPUT WINGFLOCK_IPO_OUTPUT)
  if(WINGFLOCK_IPO_SUPPORTED)
    set(CMAKE_INTERPROCEDURAL_OPTIMIZATION ON)
    add_link_options(-Wno-psabi -Wno-stringop-overflow)
  else()
    message(STATUS "wingflock: no link-time optimisation here (${WINGFLOCK_IPO_OUTPUT})")
  endif()
endif()

add_library(wingflock
  src/avoidance.cpp
  src/batch.cpp
  src/comms.cpp
  src/failures.cpp
  src/flocking.cpp
  src/laws.cpp
  src/leader.cpp
  src/metrics.cpp
  src/neighbors.cpp
  src/obstacles.cpp
  src/olfati_saber.cpp
  src/potentials.cpp
  src/replay.cpp
  src/reproduce.cpp
  src/reynolds.cpp
  src/vasarhelyi.cpp
  src/run.cpp
  src/checkpoint.cpp
  src/run_folder.cpp
  src/scenario.cpp
  src/scenario_io.cpp
  src/simulation.cpp
  src/stats.cpp
  src/sweep.cpp
  src/vehicle.cpp
  src/warnings.cpp
  src/wind.cpp
)
add_library(wingflock::wingflock ALIAS wingflock)
target_include_directories(wingflock PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_include_directories(wingflock SYSTEM PRIVATE ${RANDOM123_INCLUDE_DIR})
target_compile_options(wingflock PRIVATE ${WINGFLOCK_WARNINGS})
# RK4's helpers take AVX2 vectors by value and are always inlined (src/vehicle.cpp): GCC's note
# on their ABI, which a diagnostic pragma does not silence, is off for that file.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/vehicle.cpp PROPERTIES COMPILE_OPTIONS -Wno-psabi)
endif()
target_link_libraries(wingflock
  PUBLIC Eigen3::Eigen $<$<BOOL:${WINGFLOCK_OPENMP}>:OpenMP::OpenMP_CXX>
  PRIVATE yaml-cpp fmt::fmt nlohmann_json::nlohmann_json Boost::headers Spectra::Spectra
          Threads::Threads)

# The installed library carries machine code beside its link-time IR, so that programs built
# without link-time optimisation link it too.
if(CMAKE_INTERPROCEDURAL_OPTIMIZATION)
  target_compile_options(wingflock PRIVATE -ffat-lto-objects)
endif()

add_executable(wingflock_cli apps/main.cpp apps/laws.cpp apps/progress.cpp apps/reproduce.cpp
                             apps/sweep.cpp apps/view.cpp)
set_target_properties(wingflock_cli PROPERTIES OUTPUT_NAME wingflock)
target_compile_options(wingflock_cli PRIVATE ${WINGFLOCK_WARNINGS})
target_compile_definitions(wingflock_cli PRIVATE WINGFLOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                WINGFLOCK_VERSION="${PROJECT_VERSION}")
target_link_libraries(wingflock_cli PRIVATE wingflock::wingflock CLI11::CLI11 fmt::fmt ${CMAKE_DL_LIBS})
# results.h5 of a sweep: write_sweep_hdf5 in a library of its own, and a plugin over it that
# `wingflock sweep` loads to write the file (apps/hdf5_writer.cpp says why).
add_library(wingflock_hdf5 STATIC src/sweep_hdf5.cpp)
target_compile_options(wingflock_hdf5 PRIVATE ${WINGFLOCK_WARNINGS})
target_link_libraries(wingflock_hdf5 PUBLIC wingflock::wingflock PRIVATE PkgConfig::HDF5)
set_target_properties(wingflock wingflock_hdf5 PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_library(wingflock_h5writer MODULE apps/hdf5_writer.cpp)
target_link_libraries(wingflock_h5writer PRIVATE wingflock_hdf5)
set_target_properties(wingflock_h5writer PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
add_dependencies(wingflock_cli wingflock_h5writer)

if(MPI_CXX_FOUND)
  add_library(wingflock_mpi MODULE apps/mpi_transport.cpp)
  target_link_libraries(wingflock_mpi PRIVATE MPI::MPI_CXX)
  # Beside the program, where `wingflock sweep` looks for it.
  set_target_properties(wingflock_mpi PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  add_dependencies(wingflock_cli wingflock_mpi)
else()
  message(STATUS "MPI not found: `wingflock sweep` runs on this machine's cores only "
                 "(libopenmpi-dev adds mpirun support)")
endif()

# The programs' allocator: jemalloc on transparent huge pages (apps/allocator.cpp says why).
# The library leaves the choice to its users; the sanitizers bring their own malloc.
if(WINGFLOCK_JEMALLOC AND NOT (WINGFLOCK_SANITIZE OR WINGFLOCK_FUZZ))
  find_library(JEMALLOC_LIBRARY jemalloc REQUIRED)
  add_library(wingflock_allocator OBJECT apps/allocator.cpp)
  target_link_libraries(wingflock_allocator INTERFACE ${JEMALLOC_LIBRARY})
  target_link_libraries(wingflock_cli PRIVATE wingflock_allocator)
endif()

# The viewer template of `wingflock view`: three.js and uPlot bundled by esbuild from
# viewer/node_modules (scripts/install-deps runs `npm ci` there), put beside the binary.
# Without Node.js the C++ build goes on and `view` says what to install.
set(WINGFLOCK_VIEWER_BUILT OFF)
if(NOT WINGFLOCK_VIEWER STREQUAL "OFF")
  find_program(NODE_EXECUTABLE node)
  set(viewer_dir ${PROJECT_SOURCE_DIR}/viewer)
  if(NODE_EXECUTABLE AND EXISTS ${viewer_dir}/node_modules/esbuild)
    file(GLOB viewer_sources CONFIGURE_DEPENDS ${viewer_dir}/src/*)
    add_custom_command(
      OUTPUT ${CMAKE_BINARY_DIR}/viewer.html
      COMMAND ${NODE_EXECUTABLE} ${viewer_dir}/build.mjs ${CMAKE_BINARY_DIR}/viewer.html
      DEPENDS ${viewer_sources} ${viewer_dir}/build.mjs ${viewer_dir}/package-lock.json
      COMMENT "Bundling the 3D viewer (esbuild)"
      VERBATIM)
    add_custom_target(viewer ALL DEPENDS ${CMAKE_BINARY_DIR}/viewer.html)
    set(WINGFLOCK_VIEWER_BUILT ON)
  elseif(WINGFLOCK_VIEWER STREQUAL "ON")
    message(FATAL_ERROR "WINGFLOCK_VIEWER=ON needs Node.js and viewer/node_modules: run "
                        "scripts/install-deps")
  else()
    message(STATUS "3D viewer not built (needs Node.js and viewer/node_modules: run "
                   "scripts/install-deps); `wingflock view` will say so")
  endif()
endif()

# `cmake --install`: the library with its headers and a package config, so that another
# project's find_package(wingflock) and target_link_libraries(app wingflock::wingflock) work
# (examples/cpp), and the program.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS wingflock EXPORT wingflockTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/wingflock DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS wingflock_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS wingflock_h5writer LIBRARY DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET wingflock_mpi)
  install(TARGETS wingflock_mpi LIBRARY DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
set(WINGFLOCK_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/wingflock)
install(EXPORT wingflockTargets NAMESPACE wingflock:: DESTINATION ${WINGFLOCK_CMAKE_DIR})
configure_package_config_file(cmake/wingflockConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/wingflockConfig.cmake INSTALL_DESTINATION ${WINGFLOCK_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/wingflockConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/wingflockConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/wingflockConfigVersion.cmake
        DESTINATION ${WINGFLOCK_CMAKE_DIR})

if(WINGFLOCK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# The Python package: the extension wingflock._core (pybind11) beside the package's Python
# files in <build>/python, importable with PYTHONPATH=<build>/python (python/CMakeLists.txt).
# Not under the sanitizers, whose runtime the Python interpreter would have to load first.
if(NOT WINGFLOCK_PYTHON STREQUAL "OFF" AND NOT (WINGFLOCK_SANITIZE OR WINGFLOCK_FUZZ))
  add_subdirectory(python)
elseif(WINGFLOCK_PYTHON STREQUAL "ON")
  message(FATAL_ERROR "WINGFLOCK_PYTHON=ON is not built under the sanitizers")
endif()

if(WINGFLOCK_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

if(WINGFLOCK_FUZZ)
  add_subdirectory(fuzz)
endif()
