# toolpose::service — the live service: telemetry, data path, HTTP API on Beast, dashboard.
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)
# Sparkplug B payloads: protobuf-c (docs/architecture.md, "Sparkplug B": a C runtime of some
# 40 KB and table-driven generated code, against the C++ runtime's megabytes and per-message
# templates).
find_program(PROTOC_C protoc-c REQUIRED)
enable_language(C)
set(sparkplug_proto ${CMAKE_CURRENT_SOURCE_DIR}/proto/sparkplug_b.proto)
set(sparkplug_gen ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_command(
  OUTPUT ${sparkplug_gen}/sparkplug_b.pb-c.c ${sparkplug_gen}/sparkplug_b.pb-c.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${sparkplug_gen}
  COMMAND ${PROTOC_C} --proto_path=${CMAKE_CURRENT_SOURCE_DIR}/proto --c_out=${sparkplug_gen}
          ${sparkplug_proto}
  DEPENDS ${sparkplug_proto}
  COMMENT "protoc-c sparkplug_b.proto" VERBATIM)
# Generated C, compiled without the project's warnings into the service library.
add_library(toolpose_sparkplug_proto OBJECT ${sparkplug_gen}/sparkplug_b.pb-c.c)
target_include_directories(toolpose_sparkplug_proto PUBLIC ${sparkplug_gen})
target_link_libraries(toolpose_sparkplug_proto PUBLIC PkgConfig::PROTOBUF_C)
set_target_properties(toolpose_sparkplug_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

toolpose_library(service
  src/api.cpp
  src/api_writes.cpp
  src/auth.cpp
  src/routes.cpp
  src/app.cpp
  src/cli.cpp
  src/data_path.cpp
  src/documents.cpp
  src/historian.cpp
  src/postgres_writer.cpp
  src/history.cpp
  src/log_limit.cpp
  src/metrics.cpp
  src/mqtt.cpp
  src/mqtt_client.cpp
  src/options.cpp
  src/pose_view.cpp
  src/postgres_sink.cpp
  src/server.cpp
  src/shdr.cpp
  src/spool.cpp
  src/systemd.cpp
  src/sparkplug.cpp
  src/sparkplug_payload.cpp
  $<TARGET_OBJECTS:toolpose_sparkplug_proto>
  src/telemetry.cpp
  src/tls.cpp
)
target_link_libraries(toolpose_service
  PUBLIC toolpose::machine toolpose::can_io
  PRIVATE spdlog::spdlog CLI11::CLI11 Threads::Threads PkgConfig::MOSQUITTO OpenSSL::SSL OpenSSL::Crypto
          PkgConfig::PROTOBUF_C PkgConfig::LIBPQ ZLIB::ZLIB)
target_include_directories(toolpose_service PRIVATE ${sparkplug_gen})
toolpose_embed_text(toolpose_service dashboard_html ${CMAKE_CURRENT_SOURCE_DIR}/assets/dashboard.html)
toolpose_embed_text(toolpose_service demo_recording ${PROJECT_SOURCE_DIR}/examples/recordings/circle.log)

add_executable(toolposed main.cpp)
add_dependencies(toolposed toolpose_version)
target_include_directories(toolposed PRIVATE ${TOOLPOSE_GENERATED_DIR})
target_link_libraries(toolposed PRIVATE toolpose::service)
toolpose_set_warnings(toolposed)
