cmake_minimum_required(VERSION 3.25)
# Build times (docs/guides/install.md, "Build times"). RelWithDebInfo with -g1: line tables
# and functions, enough for a backtrace with file and line, without the variables' locations,
# which made the build a third slower (the HTTP server's sessions: 133 s at -g, 90 s at -g1); the
# packages strip either. -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g -DNDEBUG" gives gdb the locals
# back.
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG" CACHE STRING "Flags of the RelWithDebInfo build")
# Unity builds: each library's sources compiled six to a translation unit, so the headers they
# share (Asio, spdlog, nlohmann/json, CLI11, Eigen) are parsed and their templates instantiated
# once per six files, not per file: a third less CPU for toolposed. -DCMAKE_UNITY_BUILD=OFF
# compiles file by file (quicker for an edit-build loop; CI's sanitizer build does, which proves
# every file compiles on its own includes).
if(NOT DEFINED CMAKE_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
endif()
if(NOT DEFINED CMAKE_UNITY_BUILD_BATCH_SIZE)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 6)
endif()
project(toolpose VERSION 0.1.0 DESCRIPTION "Tool pose of a mill-turn machine from CAN" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(TOOLPOSE_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(TOOLPOSE_BUILD_TESTS "Build the tests" ON)
set(TOOLPOSE_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined or thread")
option(TOOLPOSE_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(TOOLPOSE_BUILD_BENCH "Build the benchmarks in bench/ (needs Google Benchmark and Orocos KDL)" OFF)

if(TOOLPOSE_SANITIZE)
  # A build configuration, so it applies to every target alike.
  add_compile_options(-fsanitize=${TOOLPOSE_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${TOOLPOSE_SANITIZE})
  if(TOOLPOSE_SANITIZE MATCHES "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC warns that TSan cannot model the fences in Boost.Asio's headers; that is not our code.
    add_compile_options(-Wno-tsan)
  endif()
endif()

if(TOOLPOSE_FUZZ)
  # libFuzzer's coverage reaches into every library (the parsers live there, not in the
  # harnesses); the harnesses add the fuzzer runtime when they link (tests/fuzz).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# ccache is used when it is installed (scripts/install-deps installs it): -DTOOLPOSE_CCACHE=OFF
# at configure time, or CCACHE_DISABLE=1 in the environment of a build, turns it off.
option(TOOLPOSE_CCACHE "Compile through ccache when it is installed" ON)
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND TOOLPOSE_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
find_package(fmt REQUIRED)  # Debian libfmt-dev (spdlog's): the pose JSON's shortest doubles
# libmosquitto (Debian libmosquitto-dev) ships a pkg-config file, no CMake package; urdfdom's
# CMake package is found only under its own prefix, its pkg-config file everywhere.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)
pkg_check_modules(PROTOBUF_C REQUIRED IMPORTED_TARGET libprotobuf-c)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)

include(cmake/ToolposeTarget.cmake)

# toolpose/version.hpp: the project version and the git revision, refreshed at every build.
set(TOOLPOSE_GENERATED_DIR ${PROJECT_BINARY_DIR}/generated)
add_custom_target(toolpose_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${TOOLPOSE_GENERATED_DIR}/toolpose/version.hpp -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${TOOLPOSE_GENERATED_DIR}/toolpose/version.hpp
  COMMENT "toolpose version")
include(cmake/Embed.cmake)

add_subdirectory(kinematics)
add_subdirectory(can)
add_subdirectory(machine)
add_subdirectory(service)
add_subdirectory(tools)

if(TOOLPOSE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(TOOLPOSE_BUILD_BENCH)
  add_subdirectory(bench)
endif()

include(cmake/Install.cmake)

if(TOOLPOSE_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
  add_subdirectory(tests)
endif()
