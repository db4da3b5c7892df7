# toolpose::service_core — what every reader of poses uses: the data path (source thread, pose
# pipeline, telemetry, history), each reader's pose view, the documents (health, machine), the
# sink interface and its registry's types, the command-line helpers, logging limits, systemd.
# No HTTP, no sink.
toolpose_library(service_core
  src/cli.cpp
  src/data_path.cpp
  src/documents.cpp
  src/history.cpp
  src/log_limit.cpp
  src/pose_view.cpp
  src/prometheus.cpp
  src/resolve.cpp
  src/systemd.cpp
  src/telemetry.cpp
)
target_link_libraries(toolpose_service_core
  PUBLIC toolpose::machine toolpose::can_io Boost::headers CLI11::CLI11 spdlog::spdlog
  PRIVATE Threads::Threads)
