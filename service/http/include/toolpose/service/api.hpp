#pragma once
/// The HTTP API (docs/interface.md; docs/guides/service.md, "HTTP API") as a pure function of the
/// request: method, target and the headers it needs in, status, headers and body out. No sockets
/// here: the server calls it, and so do the tests and fuzzers. One route table names every path,
/// the methods it takes and its typed query parameters; the event stream is served by the server
/// on top of it.

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/machine/pose.hpp"
#include "toolpose/service/documents.hpp"
#include "toolpose/service/http_counters.hpp"
#include "toolpose/service/pose_view.hpp"
#include "toolpose/service/sink.hpp"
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
  std::string allow;              ///< the Allow header for 405
  bool www_authenticate = false;  ///< 401: `WWW-Authenticate: Bearer`
  std::string cache_control = "no-store";
};

/// Splits a target into path and query parameters; false when the query is malformed.
struct Target {
  std::string_view path;
  std::vector<std::pair<std::string, std::string>> query;
};
bool parse_target(std::string_view target, Target& out);

/// The resources, as the route table names them.
enum class Resource {
  dashboard,
  pose,
  poses,
  axes,
  machine,
  tools,
  tool,        ///< PUT /api/v1/tool
  tool_entry,  ///< PUT, DELETE /api/v1/tools/N
  stream,
  healthz,
  metrics,
  mtconnect_devices
};

/// How a query parameter's text is read: `integer` a decimal ≥ 0 (no sign, no blanks), at most
/// `max`; `rate` a number ≥ 0, at most 1e6; `frame` a frame name (checked against the machine
/// by Api::frame_pair).
enum class ParamType { integer, rate, frame };

struct ParamSpec {
  std::string_view name;
  ParamType type;
  std::string_view error;  ///< the bad_request message for a value that does not read (a rate:
                           ///< what 0 means)
  std::uint64_t max = UINT64_MAX;
};

struct RouteSpec {
  std::string_view path;
  Resource resource;
  std::vector<ParamSpec> params;
  std::string_view methods = "GET, HEAD";  ///< what the route serves (the 405's Allow)
  bool numbered = false;  ///< `path` is a prefix followed by a number (Routed::integer("number"))
};

/// The table of every route.
const std::vector<RouteSpec>& routes();

/// A request matched to its route, its query read and checked: a parameter the route does not
/// take, one given twice, or a value that does not read is a bad_request naming it.
struct Routed {
  const RouteSpec* route = nullptr;  ///< null when `error` is set
  std::optional<ApiResponse> error;  ///< 400, 404 or 405, ready to send
  /// The given parameters' values, by name (integers exactly; rates as doubles).
  std::vector<std::pair<std::string_view, double>> numbers;
  std::vector<std::pair<std::string_view, std::uint64_t>> integers;
  std::vector<std::pair<std::string_view, std::string>> strings;
  std::optional<std::uint64_t> integer(std::string_view name) const;
  const std::string* string(std::string_view name) const;
  std::optional<double> number(std::string_view name) const;
};
Routed route_request(const ApiRequest& request);

/// A JSON error body `{"error": {"code", "message"}}` with its status.
ApiResponse error_response(int status, std::string_view code, std::string_view message);

/// Parses a non-negative decimal integer (no sign, no spaces); nullopt otherwise.
std::optional<std::uint64_t> parse_count(std::string_view s);

class Api {
 public:
  /// `sinks`: the service's, whose status /healthz and /metrics show (filled after this is
  /// made; null: none).
  Api(const machine::MachineSetup& setup, Telemetry& telemetry, ApiConfig config,
      std::string_view dashboard_html, const Sinks* sinks = nullptr);

  /// Everything but the stream. Unknown paths 404, other methods 405 (with Allow), bad queries
  /// 400 (route_request).
  ApiResponse handle(const ApiRequest& request);
  /// How a write's file step runs: `job` off the I/O thread, then `then` with its result ("" or
  /// why it failed) back on it. Unset: both at once, on the caller's thread.
  using Offload =
      std::function<void(std::function<std::string()> job, std::function<void(std::string)> then)>;
  void set_offload(Offload offload);
  /// A write (docs/interface.md, "Writes"): the JSON body (already checked for type and size)
  /// and the NAME of the token that made it, for the log. The tool table's file is written
  /// through the offload; `done` gets the answer on the I/O thread once it is written (or could
  /// not be). Writes run one at a time, in the order they came.
  void write_async(const Routed& routed, std::string_view method, std::string_view body,
                   const std::string& who, std::function<void(ApiResponse)> done);
  /// HTTP's counters, which the server and its sessions count and /metrics shows.
  HttpCounters& counters() { return counters_; }
  /// Writes answered, by endpoint, for /metrics.
  const std::vector<std::pair<std::string, std::uint64_t>>& writes() const { return writes_; }
  /// The same for a request already routed (the server routes once).
  ApiResponse handle(const Routed& routed);

  /// The frame pair a request asks for (`?reference=&tool=`, each defaulting to the machine's;
  /// docs/interface.md, "Any frame pair"), or the bad_request that lists the frames.
  std::optional<ApiResponse> frame_pair(const Routed& routed, machine::FramePair& out) const;

  /// The API's own view of the history (its thread's): poses as the endpoints and the event
  /// streams print them.
  PoseView& view() { return view_; }

  static constexpr std::uint64_t kDefaultCount = 100;
  static constexpr std::uint64_t kMaxCount = 10000;

 private:
  ApiResponse pose(const Routed& r);
  ApiResponse poses(const Routed& r);
  ApiResponse axes();
  ApiResponse machine();
  ApiResponse tools();
  // A change of the tool table, to be made once its file is written: the table after it, the
  // log lines, the answer.
  struct TableChange {
    machine::ToolTable next;
    std::string failed;  ///< "tools: NAME could not write tool N"
    std::string done;    ///< "tools: NAME replaced tool N"
    ApiResponse answer;
  };
  using WriteOutcome = std::variant<ApiResponse, TableChange>;
  WriteOutcome begin_write(const Routed& routed, std::string_view method, std::string_view body,
                           const std::string& who);
  ApiResponse commit(TableChange& change, const std::string& why);
  void count_write(const Routed& routed, const ApiResponse& r);
  void next_write();
  struct QueuedWrite {
    Routed routed;
    std::string method, body, who;
    std::function<void(ApiResponse)> done;
  };
  std::deque<QueuedWrite> queued_writes_;
  bool writing_ = false;
  Offload offload_;
  ApiResponse put_tool(const Routed& r, std::string_view body, const std::string& who);
  WriteOutcome put_tool_entry(const Routed& r, std::string_view body, const std::string& who);
  WriteOutcome delete_tool_entry(const Routed& r, const std::string& who);
  ApiResponse health();
  ApiResponse metrics();
  ApiResponse mtconnect_devices();

  void append_drive(std::string& out, std::size_t value, const DriveTelemetry& drives,
                    std::int64_t now_ns) const;
  machine::MachineSetup setup_;
  Telemetry& telemetry_;
  ApiConfig config_;
  std::string_view dashboard_;
  PoseView view_;
  machine::FramePair default_frames_;
  const machine::DriveLayout* drive_layout_;  // CANopen machines, else null (the view's)
  MachineDocument machine_document_;
  const Sinks* sinks_;       // their /healthz members and /metrics families; null: none
  std::string devices_xml_;  // made on the first request
  // The latest pose, rendered once per sequence.
  std::uint64_t cached_sequence_ = 0;
  std::string cached_pose_;

 public:
  /// Responses by status code, for /metrics.
  void count_response(int status);

 private:
  std::vector<std::pair<int, std::uint64_t>> responses_;
  HttpCounters counters_;
  std::vector<std::pair<std::string, std::uint64_t>> writes_;
};

}  // namespace toolpose::service
