# toolposed: the live service, in rooms (docs/architecture.md, "Rooms and links"), one library
# target each, whose links say the direction: core ← http; core ← each sink; the wiring (this
# folder's src/: the command line and run_service) links them all. HTTP links no sink, no sink
# links HTTP, the core neither. The historian's writer (historian/) is the library that
# `toolpose replay --postgres` shares with the PostgreSQL sink.
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)

add_subdirectory(core)
add_subdirectory(http)
add_subdirectory(historian)

# The sinks (docs/architecture.md, "Sinks"): a folder each, whose CMakeLists.txt makes its
# library with toolpose_sink(); adding a sink is one line here. The order is their options'
# in --help and the order they start.
add_subdirectory(mqtt)
add_subdirectory(shdr)
add_subdirectory(sparkplug)
add_subdirectory(historian/sink)

# The registry of the sinks above, generated from what they registered (SinkKinds::registered).
get_property(toolpose_sink_kinds GLOBAL PROPERTY TOOLPOSE_SINK_KINDS)
set(TOOLPOSE_SINK_DECLARATIONS "")
set(TOOLPOSE_SINK_ENTRIES "")
set(sink_targets "")
foreach(kind IN LISTS toolpose_sink_kinds)
  string(APPEND TOOLPOSE_SINK_DECLARATIONS "std::unique_ptr<SinkKind> sink_kind_${kind}();\n")
  string(APPEND TOOLPOSE_SINK_ENTRIES "  kinds.add(sink_kind_${kind}());\n")
  list(APPEND sink_targets toolpose::service_${kind})
endforeach()
configure_file(src/sink_registry.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/sink_registry.cpp
               @ONLY)

toolpose_library(service
  src/app.cpp
  src/options.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/sink_registry.cpp
)
target_link_libraries(toolpose_service
  PUBLIC toolpose::service_core
  PRIVATE toolpose::service_http ${sink_targets} spdlog::spdlog CLI11::CLI11 Threads::Threads)
toolpose_embed_text(toolpose_service dashboard_html ${CMAKE_CURRENT_SOURCE_DIR}/assets/dashboard.html)
toolpose_embed_text(toolpose_service demo_recording ${PROJECT_SOURCE_DIR}/examples/recordings/circle.log)

add_executable(toolposed main.cpp)
add_dependencies(toolposed toolpose_version)
target_include_directories(toolposed PRIVATE ${TOOLPOSE_GENERATED_DIR})
target_link_libraries(toolposed PRIVATE toolpose::service)
toolpose_set_warnings(toolposed)
