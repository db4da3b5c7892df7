# Benchmarks (docs/performance.md). Built only with -DTOOLPOSE_BUILD_BENCH=ON, in Release, by bench/run; CI does
# not build or run them (timings on shared machines are noisy).
find_package(benchmark REQUIRED)
find_package(orocos_kdl REQUIRED)

# KDL's config names its library but exports no imported target.
find_library(TOOLPOSE_KDL_LIBRARY NAMES ${orocos_kdl_LIBRARIES} REQUIRED)

add_executable(bench_fk bench_fk.cpp)
target_link_libraries(bench_fk PRIVATE toolpose::machine ${TOOLPOSE_KDL_LIBRARY}
                                       benchmark::benchmark)
target_include_directories(bench_fk SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_compile_definitions(bench_fk PRIVATE TOOLPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
toolpose_set_warnings(bench_fk)

add_executable(bench_path bench_path.cpp)
target_link_libraries(bench_path PRIVATE toolpose::machine toolpose::can benchmark::benchmark)
target_compile_definitions(bench_path PRIVATE TOOLPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
toolpose_set_warnings(bench_path)
