# Project-wide compile settings, applied target by target (no global include_directories).
function(toolpose_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    # GCC 12 at -O3 reports impossible memcpy overlaps inside std::string (GCC bug 105651).
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  if(TOOLPOSE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# toolpose_library(NAME SOURCES...): the library of one source folder, `toolpose_NAME` with the
# alias `toolpose::NAME`, its include/ directory public, the project's warnings on.
function(toolpose_library name)
  add_library(toolpose_${name} ${ARGN})
  add_library(toolpose::${name} ALIAS toolpose_${name})
  target_include_directories(toolpose_${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                    $<INSTALL_INTERFACE:include>)
  set_target_properties(toolpose_${name} PROPERTIES EXPORT_NAME ${name})
  toolpose_set_warnings(toolpose_${name})
endfunction()

# toolpose_sink(NAME SOURCES src... [LIBS lib...]): a sink's room (docs/architecture.md,
# "Sinks"): the library toolpose::service_NAME on the service's core, and its entry in the sink
# registry, which service/CMakeLists.txt generates from every sink's entry. The folder's source
# defines `std::unique_ptr<SinkKind> toolpose::service::sink_kind_NAME()`.
function(toolpose_sink name)
  cmake_parse_arguments(S "" "" "SOURCES;LIBS" ${ARGN})
  toolpose_library(service_${name} ${S_SOURCES})
  target_link_libraries(toolpose_service_${name} PUBLIC toolpose::service_core ${S_LIBS})
  set_property(GLOBAL APPEND PROPERTY TOOLPOSE_SINK_KINDS ${name})
endfunction()

# toolpose_add_test(NAME LIBS lib... [DEFINITIONS def...]): one GoogleTest executable from
# NAME.cpp, its tests registered with CTest one by one.
function(toolpose_add_test name)
  cmake_parse_arguments(T "" "" "LIBS;DEFINITIONS;DEPENDS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE TOOLPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             ${T_DEFINITIONS})
  if(T_DEPENDS)
    add_dependencies(${name} ${T_DEPENDS})
  endif()
  toolpose_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST)
endfunction()
