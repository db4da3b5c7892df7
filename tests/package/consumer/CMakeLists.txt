# An outside project that uses an installed toolpose through its CMake package.
cmake_minimum_required(VERSION 3.25)
project(toolpose_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(toolpose 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE toolpose::machine)
