# libFuzzer targets (clang only): cmake --preset fuzz && cmake --build --preset fuzz
foreach(target scenario override neighbors sweep)
  add_executable(wingflock_${target}_fuzz ${target}_fuzz.cpp)
  target_link_libraries(wingflock_${target}_fuzz PRIVATE wingflock::wingflock)
  target_compile_options(wingflock_${target}_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_options(wingflock_${target}_fuzz PRIVATE -fsanitize=fuzzer)
endforeach()
target_compile_definitions(wingflock_sweep_fuzz PRIVATE WINGFLOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
