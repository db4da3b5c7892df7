#pragma once
/// toolposed's command line (docs/guides/service.md), read once at the edge into a typed struct.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "toolpose/service/sink.hpp"

namespace toolpose::service {

struct ServiceOptions {
  std::string version;  ///< `toolposed 0.1.0 (git ...)`, set by main before parsing (--version)
  std::string machine_path;
  std::string can_interface;
  std::string replay_file;
  double rate = 1;
  bool loop = false;
  bool demo = false;
  std::string listen = "127.0.0.1:8080";
  std::size_t max_connections = 512;  ///< HTTP connections, event streams included
  double stream_coalesce_ms = 5;  ///< --stream-coalesce-ms: event-stream writes at most so often
  std::string tls_cert;           ///< --tls-cert FILE (docs/interface.md, "HTTPS")
  std::string tls_key;            ///< --tls-key FILE
  std::string tls_client_ca;      ///< --tls-client-ca FILE: mutual TLS
  std::string api_tokens;         ///< --api-tokens FILE (docs/interface.md, "Tokens")
  bool read_needs_token = false;
  std::vector<std::string> cors_origins;  ///< --cors-origin, repeatable
  std::uint64_t history = 100000;
  double stale_ms = 500;
  std::string pose_on;  ///< empty: the machine's default (sync for CANopen, else cycle)
  double cycle_timeout_ms = 20;
  std::string reference;  ///< --reference: empty keeps the machine's reference_frame
  std::string tool;       ///< --tool: empty keeps the machine's tool_frame
  std::optional<std::int32_t> tool_number;  ///< --tool-number: the initial active tool
  std::string log_level = "info";
  int receive_buffer_bytes = 0;  ///< --rcvbuf: SO_RCVBUF of the CAN socket; 0 = system default
  /// The sinks, each with its own options (docs/architecture.md, "Sinks"): a sink is off
  /// unless its options ask for it.
  SinkKinds sinks = SinkKinds::registered();
  std::string mtconnect_uuid;
};

/// Parses argv. Returns the exit code when the program should end right away (0 after --help,
/// 2 for a usage error, with the message printed), nothing when it should run.
std::optional<int> parse_options(int argc, char** argv, ServiceOptions& out);

}  // namespace toolpose::service
