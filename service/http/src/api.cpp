#include "toolpose/service/api.hpp"

#include <chrono>

#include <algorithm>
#include <cmath>

#include "toolpose/can/decode.hpp"
#include "toolpose/can/eds.hpp"
#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/mtconnect.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/machine/pose_pipeline.hpp"
#include "toolpose/service/metrics.hpp"

namespace toolpose::service {

using machine::append_number;
using machine::append_string;

namespace {}  // namespace

Api::Api(const machine::MachineSetup& setup, Telemetry& telemetry, ApiConfig config,
         std::string_view dashboard_html, const Sinks* sinks)
    : setup_(setup),
      telemetry_(telemetry),
      config_(std::move(config)),
      dashboard_(dashboard_html),
      view_(setup, telemetry, config_.stale_ms, config_.euler_order),
      default_frames_(view_.default_frames()),
      drive_layout_(view_.drive_layout()),
      machine_document_(setup),
      sinks_(sinks) {}

void Api::count_response(int status) {
  for (auto& [code, n] : responses_) {
    if (code == status) {
      ++n;
      return;
    }
  }
  responses_.emplace_back(status, 1);
}

std::optional<ApiResponse> Api::frame_pair(const Routed& routed, machine::FramePair& out) const {
  out = default_frames_;
  const std::pair<std::string_view, int*> params[] = {{"reference", &out.reference},
                                                      {"tool", &out.tool}};
  for (const auto& [name, index] : params) {
    const std::string* frame = routed.string(name);
    if (!frame) continue;
    try {
      *index = machine::frame_index(*setup_.machine, *frame);
    } catch (const std::invalid_argument& e) {
      return error_response(400, "bad_request", std::string(name) + ": " + e.what());
    }
  }
  return std::nullopt;
}

ApiResponse Api::handle(const ApiRequest& request) {
  return handle(route_request(request));
}

ApiResponse Api::handle(const Routed& routed) {
  if (routed.error) return *routed.error;
  switch (routed.route->resource) {
    case Resource::dashboard: {  // ?reference=&tool=: the frame pair the page shows
      machine::FramePair frames;
      if (auto error = frame_pair(routed, frames)) return *error;
      ApiResponse r;
      r.content_type = "text/html; charset=utf-8";
      r.body = std::string(dashboard_);
      r.cache_control = "no-cache";
      return r;
    }
    case Resource::pose:
      return pose(routed);
    case Resource::poses:
      return poses(routed);
    case Resource::axes:
      return axes();
    case Resource::machine:
      return machine();
    case Resource::tools:
      return tools();
    case Resource::tool:
    case Resource::tool_entry:
      break;  // writes: Api::write, with their body
    case Resource::mtconnect_devices:
      return mtconnect_devices();
    case Resource::healthz:
      return health();
    case Resource::metrics:
      return metrics();
    case Resource::stream:
      break;
  }
  return error_response(404, "not_found", "the event stream and writes are served by the server");
}

ApiResponse Api::pose(const Routed& q) {
  machine::FramePair frames;
  if (auto error = frame_pair(q, frames)) return *error;
  const Telemetry::Snapshot b = telemetry_.history_bounds();
  if (b.empty) return error_response(503, "no_pose", "no pose yet: not every axis has been seen");
  if (frames.reference != default_frames_.reference || frames.tool != default_frames_.tool) {
    ApiResponse r;
    if (!view_.render(b.last_sequence, r.body, frames)) {
      return error_response(503, "no_pose", "no pose yet");
    }
    return r;
  }
  if (b.last_sequence != cached_sequence_) {
    cached_pose_.clear();
    if (!view_.render(b.last_sequence, cached_pose_)) {
      return error_response(503, "no_pose", "no pose yet");
    }
    cached_sequence_ = b.last_sequence;
  }
  ApiResponse r;
  r.body = cached_pose_;
  return r;
}

ApiResponse Api::poses(const Routed& q) {
  machine::FramePair frames;
  if (auto error = frame_pair(q, frames)) return *error;
  const Telemetry::Snapshot b = telemetry_.history_bounds();
  const std::uint64_t first = b.empty ? b.last_sequence + 1 : b.first_sequence;
  const std::uint64_t last = b.last_sequence;
  const std::uint64_t next = last + 1;
  std::uint64_t from = first;
  std::uint64_t count = kDefaultCount;
  if (auto f = q.integer("from")) from = *f;
  if (auto c = q.integer("count")) count = *c;
  if (auto l = q.integer("last")) {  // the newest N poses (an addition to from/count)
    if (q.integer("from") || q.integer("count")) {
      return error_response(400, "bad_request", "last goes without from and count");
    }
    count = *l;
    from = std::max(first, next > *l ? next - *l : 0);
  }
  if (from < first || from > next) {
    return error_response(400, "out_of_range",
                          "from=" + std::to_string(from) + " is outside the history [" +
                              std::to_string(first) + ", " + std::to_string(next) + "]");
  }
  ApiResponse r;
  r.body = "{\"first_sequence\":" + std::to_string(first) +
           ",\"last_sequence\":" + std::to_string(last) +
           ",\"next_sequence\":" + std::to_string(next) + ",\"poses\":[";
  bool first_pose = true;
  for (std::uint64_t s = from; s <= last && s < from + count; ++s) {
    if (!first_pose) r.body += ',';
    const std::size_t mark = r.body.size();
    if (!view_.render(s, r.body,
                      frames)) {  // overwritten while we read: stop at what is still held
      r.body.resize(mark > 0 && !first_pose ? mark - 1 : mark);
      break;
    }
    first_pose = false;
  }
  r.body += "]}";
  return r;
}

// The drive member of a value from a CANopen node (`,"drive":{...}`), nothing otherwise.
void Api::append_drive(std::string& out, std::size_t value, const DriveTelemetry& drives,
                       std::int64_t now_ns) const {
  if (!drive_layout_ || drive_layout_->node_of_value[value] < 0) return;
  const auto k = static_cast<std::size_t>(drive_layout_->node_of_value[value]);
  out += ",\"drive\":";
  machine::append_drive_json(out, drive_layout_->node_ids[k], drives.nodes[k], now_ns);
}

ApiResponse Api::axes() {
  const auto axes = telemetry_.axes();
  const DriveTelemetry drives = telemetry_.drives();
  const std::int64_t now = telemetry_.source_now_ns(steady_now_ns());
  const machine::Machine& m = *setup_.machine;
  ApiResponse r;
  r.body = "{\"axes\":{";
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    if (i) r.body += ',';
    append_string(r.body, m.values[i].name);
    const AxisSnapshot& a = axes[i];
    r.body += ":{\"value\":";
    if (a.updates == 0) {
      r.body += "null,\"unit\":";
      append_string(r.body, m.values[i].unit);
      r.body += ",\"time\":null,\"timestamp_ns\":null,\"age_ms\":null,\"stale\":true,\"updates\":0";
      append_drive(r.body, i, drives, now);
      r.body += '}';
      continue;
    }
    append_number(r.body, a.value);
    r.body += ",\"unit\":";
    append_string(r.body, m.values[i].unit);
    r.body += ",\"time\":\"" + can::iso_time(a.time_ns) +
              "\",\"timestamp_ns\":" + std::to_string(a.time_ns);
    const double age_ms = std::max(0.0, static_cast<double>(now - a.time_ns) / 1e6);
    r.body += ",\"age_ms\":";
    append_number(r.body, age_ms);
    const bool stale = age_ms > config_.stale_ms || view_.heartbeat_lost(i, drives, now);
    r.body += stale ? ",\"stale\":true" : ",\"stale\":false";
    r.body += ",\"updates\":" + std::to_string(a.updates);
    append_drive(r.body, i, drives, now);
    r.body += '}';
  }
  r.body += "}}";
  return r;
}

ApiResponse Api::machine() {
  ApiResponse r;
  r.body = machine_document_.json(view_);
  r.cache_control = "no-cache";
  return r;
}

ApiResponse Api::tools() {
  const machine::Machine& m = *setup_.machine;
  if (!m.tools) {
    return error_response(404, "not_found",
                          "machine '" + m.name + "' has no tools (docs/interface.md, \"Tools\")");
  }
  const machine::Tools& t = *m.tools;
  nlohmann::ordered_json j = {{"mount_frame", t.mount_frame}, {"tip_frame", t.tip_frame}};
  j["table"] =
      t.table_file.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(t.table_file);
  j["active"] = machine::active_tool_json(t.active);
  // The tool of the newest pose, as that pose shows it (null before the first pose or tool).
  const Telemetry::Snapshot b = telemetry_.history_bounds();
  std::string tool = "null";
  if (!b.empty && view_.load(b.last_sequence)) {
    tool.clear();
    machine::append_tool_json(tool, m, view_.info().tool_number, view_.current_tools());
    tool.erase(0, std::string_view(",\"tool\":").size());
  }
  j["tool"] = nlohmann::ordered_json::parse(tool);
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const machine::Tool& tool_entry : view_.current_tools()->tools)
    list.push_back(machine::tool_to_json(tool_entry));
  j["tools"] = std::move(list);
  ApiResponse r;
  r.body = j.dump();
  r.cache_control = "no-cache";
  return r;
}

ApiResponse Api::health() {
  const HealthReport h = health_report(view_, telemetry_, config_, sinks_);
  ApiResponse r;
  r.status = h.http_status;
  r.body = h.body;
  return r;
}

ApiResponse Api::mtconnect_devices() {
  if (devices_xml_.empty()) {
    const std::string uuid = config_.mtconnect_uuid.empty() ? "toolpose-" + setup_.machine->name
                                                            : config_.mtconnect_uuid;
    const auto now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
    devices_xml_ =
        machine::mtconnect_devices_xml(*setup_.machine, drive_layout_, uuid, can::iso_time(now));
  }
  ApiResponse r;
  r.content_type = "application/xml";
  r.body = devices_xml_;
  r.cache_control = "no-cache";
  return r;
}

ApiResponse Api::metrics() {
  ApiResponse r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  r.body =
      render_metrics(telemetry_, responses_, counters_, drive_layout_,
                     telemetry_.source_now_ns(steady_now_ns()), setup_.machine->tools.has_value());
  if (setup_.machine->tools) {  // docs/interface.md, "Writes"
    r.body +=
        "# HELP toolpose_http_writes_total Writes answered 200, by endpoint.\n"
        "# TYPE toolpose_http_writes_total counter\n";
    for (const char* endpoint : {"/api/v1/tool", "/api/v1/tools/N"}) {
      std::uint64_t n = 0;
      for (const auto& [e, count] : writes_) n += e == endpoint ? count : 0;
      r.body += "toolpose_http_writes_total{endpoint=\"" + std::string(endpoint) + "\"} " +
                std::to_string(n) + "\n";
    }
  }
  if (sinks_) sinks_->append_metrics(r.body);
  return r;
}

}  // namespace toolpose::service
