# A program that uses an installed wingflock:
#   cmake --install build/release --prefix /tmp/wingflock
#   cmake -S examples/cpp -B /tmp/example -DCMAKE_PREFIX_PATH=/tmp/wingflock
#   cmake --build /tmp/example && /tmp/example/step_a_swarm scenarios/paper/case1.yaml
cmake_minimum_required(VERSION 3.25)
project(wingflock_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(wingflock 0.1 REQUIRED)
add_executable(step_a_swarm main.cpp)
target_link_libraries(step_a_swarm PRIVATE wingflock::wingflock)
