# The Sparkplug B edge node (docs/guides/mqtt.md), on the MQTT room's broker connection.
# Payloads: protobuf-c (docs/architecture.md, "Sparkplug B": a C runtime of some 40 KB and
# table-driven generated code, against the C++ runtime's megabytes and per-message templates).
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
# Generated C, compiled without the project's warnings.
add_library(toolpose_sparkplug_proto OBJECT ${sparkplug_gen}/sparkplug_b.pb-c.c)
target_include_directories(toolpose_sparkplug_proto PUBLIC ${sparkplug_gen})
target_link_libraries(toolpose_sparkplug_proto PUBLIC PkgConfig::PROTOBUF_C)
set_target_properties(toolpose_sparkplug_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

toolpose_sink(sparkplug
  SOURCES src/sparkplug.cpp src/sparkplug_payload.cpp $<TARGET_OBJECTS:toolpose_sparkplug_proto>
  LIBS toolpose::service_mqtt PkgConfig::PROTOBUF_C)
target_include_directories(toolpose_service_sparkplug PRIVATE ${sparkplug_gen})
