# toolpose::service — the live service: telemetry, data path, HTTP API on Beast, dashboard.
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)

toolpose_library(service
  src/api.cpp
  src/api_writes.cpp
  src/auth.cpp
  src/routes.cpp
  src/app.cpp
  src/cli.cpp
  src/data_path.cpp
  src/documents.cpp
  src/history.cpp
  src/metrics.cpp
  src/mqtt.cpp
  src/mqtt_client.cpp
  src/options.cpp
  src/pose_view.cpp
  src/server.cpp
  src/shdr.cpp
  src/telemetry.cpp
  src/tls.cpp
)
target_link_libraries(toolpose_service
  PUBLIC toolpose::machine toolpose::can_io
  PRIVATE spdlog::spdlog CLI11::CLI11 Threads::Threads PkgConfig::MOSQUITTO OpenSSL::SSL OpenSSL::Crypto)
toolpose_embed_text(toolpose_service dashboard_html ${CMAKE_CURRENT_SOURCE_DIR}/assets/dashboard.html)
toolpose_embed_text(toolpose_service demo_recording ${PROJECT_SOURCE_DIR}/examples/recordings/circle.log)

add_executable(toolposed main.cpp)
add_dependencies(toolposed toolpose_version)
target_include_directories(toolposed PRIVATE ${TOOLPOSE_GENERATED_DIR})
target_link_libraries(toolposed PRIVATE toolpose::service)
toolpose_set_warnings(toolposed)
