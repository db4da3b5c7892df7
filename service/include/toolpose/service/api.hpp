#pragma once
/// The HTTP API of contract §7 as a pure function of the request: method, target and the
/// headers it needs in, status, headers and body out. No sockets here: the server calls it, and
/// so do the tests and fuzzers. The event stream is served by the server on top of it.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/machine/pose.hpp"
#include "toolpose/service/telemetry.hpp"

namespace toolpose::service {

struct ApiRequest {
  std::string_view method;  ///< "GET", "HEAD", ...
  std::string_view target;  ///< path and query
};

struct ApiResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::string allow;  ///< the Allow header for 405
  std::string cache_control = "no-store";
};

/// Splits a target into path and query parameters; false when the query is malformed.
struct Target {
  std::string_view path;
  std::vector<std::pair<std::string, std::string>> query;
  std::optional<std::string_view> param(std::string_view name) const;
};
bool parse_target(std::string_view target, Target& out);

/// A JSON error body `{"error": {"code", "message"}}` with its status.
ApiResponse error_response(int status, std::string_view code, std::string_view message);

/// Parses a non-negative decimal integer (no sign, no spaces); nullopt otherwise.
std::optional<std::uint64_t> parse_count(std::string_view s);

struct ApiConfig {
  double stale_ms = 500;
  std::string source_kind;  ///< "socketcan" or "replay"
  std::string source_name;
  kinematics::EulerOrder euler_order = kinematics::EulerOrder::ZYX;
};

class Api {
 public:
  Api(const machine::MachineSetup& setup, Telemetry& telemetry, ApiConfig config,
      std::string_view dashboard_html);

  /// Everything but the stream. Unknown paths 404, other methods 405 (with Allow).
  ApiResponse handle(const ApiRequest& request);

  /// The pose object of history entry `sequence`, rendered again from its joint values; false
  /// when the history no longer holds it.
  bool render_pose(std::uint64_t sequence, std::string& out);

  static constexpr std::uint64_t kDefaultCount = 100;
  static constexpr std::uint64_t kMaxCount = 10000;

 private:
  ApiResponse pose();
  ApiResponse poses(const Target& t);
  ApiResponse axes();
  ApiResponse machine();
  ApiResponse health();
  ApiResponse metrics();

  machine::MachineSetup setup_;
  Telemetry& telemetry_;
  ApiConfig config_;
  std::string_view dashboard_;
  machine::PoseSolver solver_;
  machine::Pose pose_;
  machine::LivePoseInfo info_;
  PoseHistory::Record record_;
  std::string machine_json_;
  // The latest pose, rendered once per sequence.
  std::uint64_t cached_sequence_ = 0;
  std::string cached_pose_;

 public:
  /// Responses by status code, for /metrics.
  void count_response(int status);

 private:
  std::vector<std::pair<int, std::uint64_t>> responses_;
};

}  // namespace toolpose::service
