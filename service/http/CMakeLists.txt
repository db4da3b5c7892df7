# toolpose::service_http — the HTTP server on Beast (plain and TLS sessions, event streams), the
# routes and the API behind them, writes, tokens, TLS contexts, /metrics, and HTTP's counters.
# Links the core, never a sink (the sinks' health and metrics come through the Sink interface).
toolpose_library(service_http
  src/api.cpp
  src/api_writes.cpp
  src/auth.cpp
  src/metrics.cpp
  src/routes.cpp
  src/server.cpp
  src/session_plain.cpp
  src/session_tls.cpp
  src/tls.cpp
)
target_link_libraries(toolpose_service_http
  PUBLIC toolpose::service_core
  PRIVATE Threads::Threads OpenSSL::SSL OpenSSL::Crypto)
# The two session types hold most of the build's work (the Beast stack of each stream type):
# each compiles alone, beside everything else, not in a unity batch.
set_source_files_properties(src/session_plain.cpp src/session_tls.cpp
                            PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
