# toolpose::service — the live service: telemetry, data path, HTTP API on Beast, dashboard.
find_package(spdlog REQUIRED)

add_library(toolpose_service
  src/api.cpp
  src/app.cpp
  src/data_path.cpp
  src/history.cpp
  src/metrics.cpp
  src/options.cpp
  src/server.cpp
  src/telemetry.cpp
)
add_library(toolpose::service ALIAS toolpose_service)
target_include_directories(toolpose_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(toolpose_service
  PUBLIC toolpose::machine toolpose::can Boost::headers
  PRIVATE spdlog::spdlog CLI11::CLI11 Threads::Threads)
toolpose_embed_text(toolpose_service dashboard_html ${CMAKE_CURRENT_SOURCE_DIR}/assets/dashboard.html)
toolpose_embed_text(toolpose_service demo_recording ${PROJECT_SOURCE_DIR}/examples/recordings/circle.log)
toolpose_set_warnings(toolpose_service)

add_executable(toolposed main.cpp)
target_link_libraries(toolposed PRIVATE toolpose::service)
toolpose_set_warnings(toolposed)
