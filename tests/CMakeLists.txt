find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(wingflock_tests
  avoidance_test.cpp
  batch_test.cpp
  cli_test.cpp
  comms_test.cpp
  external_law_test.cpp
  failures_test.cpp
  flocking_test.cpp
  leader_test.cpp
  math_test.cpp
  metrics_test.cpp
  neighbors_test.cpp
  obstacles_test.cpp
  parallel_test.cpp
  plot_test.cpp
  potentials_test.cpp
  replay_test.cpp
  reproduce_test.cpp
  run_folder_test.cpp
  run_test.cpp
  scenario_io_test.cpp
  simulation_test.cpp
  stats_test.cpp
  sweep_test.cpp
  text_file_test.cpp
  vehicle_test.cpp
  wind_test.cpp
)
target_compile_options(wingflock_tests PRIVATE ${WINGFLOCK_WARNINGS})
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 warns falsely on `"text" + std::string + ...` chains at -O2 (its bug 105651).
  target_compile_options(wingflock_tests PRIVATE -Wno-restrict)
endif()
target_compile_definitions(wingflock_tests PRIVATE
  WINGFLOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  WINGFLOCK_CLI="$<TARGET_FILE:wingflock_cli>")
target_link_libraries(wingflock_tests PRIVATE wingflock::wingflock GTest::gtest_main fmt::fmt
  nlohmann_json::nlohmann_json)
add_dependencies(wingflock_tests wingflock_cli)
gtest_discover_tests(wingflock_tests DISCOVERY_TIMEOUT 60)

# The program runs on jemalloc with its options in force (a misspelt option is only a warning
# at start-up): jemalloc's statistics at exit name the options it took. metadata_thp shows
# "auto" wherever the options were read; thp itself reads "not supported" on a kernel without
# transparent huge pages, whatever was asked.
if(TARGET wingflock_allocator)
  add_test(NAME cli.allocator
           COMMAND ${CMAKE_COMMAND} -E env MALLOC_CONF=stats_print:true
                   $<TARGET_FILE:wingflock_cli> --help)
  set_tests_properties(cli.allocator PROPERTIES
    PASS_REGULAR_EXPRESSION "opt\\.metadata_thp: \"auto\""
    FAIL_REGULAR_EXPRESSION "<jemalloc>")
endif()

# The 3D replay in a headless browser: Debian's Chromium driven by playwright-core.
if(WINGFLOCK_VIEWER_BUILT)
  add_test(NAME viewer.data
           COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/viewer/test/data.test.mjs)
  find_program(CHROMIUM_EXECUTABLE chromium)
  if(CHROMIUM_EXECUTABLE)
    add_test(NAME viewer.browser
             COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/viewer/test/browser.test.mjs)
    set_tests_properties(viewer.browser PROPERTIES
      TIMEOUT 600
      ENVIRONMENT "WINGFLOCK=$<TARGET_FILE:wingflock_cli>;WINGFLOCK_SOURCE_DIR=${PROJECT_SOURCE_DIR};CHROMIUM=${CHROMIUM_EXECUTABLE};WINGFLOCK_SCREENSHOTS=${CMAKE_BINARY_DIR}/screenshots")
  elseif(WINGFLOCK_VIEWER STREQUAL "ON")
    message(FATAL_ERROR "WINGFLOCK_VIEWER=ON: the browser test needs Debian's chromium "
                        "(scripts/install-deps installs it)")
  else()
    message(STATUS "browser test of the viewer skipped: no chromium")
  endif()
endif()

# The installed package serves another project: examples/cpp built against it and run. Not
# under the sanitizers, whose instrumented library needs their runtime in the program too.
if(NOT (WINGFLOCK_SANITIZE OR WINGFLOCK_FUZZ))
  add_test(NAME package.example
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/test-package ${CMAKE_BINARY_DIR})
  set_tests_properties(package.example PROPERTIES
    PASS_REGULAR_EXPRESSION "t = 10.00 s, 20 UAVs, mean position"
    TIMEOUT 300)
endif()
