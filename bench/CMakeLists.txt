find_package(benchmark REQUIRED)

add_executable(wingflock_bench run_bench.cpp)
target_compile_options(wingflock_bench PRIVATE ${WINGFLOCK_WARNINGS})
target_compile_definitions(wingflock_bench PRIVATE WINGFLOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(wingflock_bench PRIVATE wingflock::wingflock benchmark::benchmark)
if(TARGET wingflock_allocator)
  target_link_libraries(wingflock_bench PRIVATE wingflock_allocator)  # as the program runs
endif()
