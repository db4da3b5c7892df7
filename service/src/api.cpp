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

namespace {

std::int64_t steady_now() {
  return can::SteadyClock().now_ns();
}

}  // namespace

Api::Api(const machine::MachineSetup& setup, Telemetry& telemetry, ApiConfig config,
         std::string_view dashboard_html)
    : setup_(setup), telemetry_(telemetry), config_(std::move(config)), dashboard_(dashboard_html) {
  info_.samples.resize(setup.machine->values.size());
  info_.rates.resize(setup.machine->values.size());
  default_frames_ = machine::default_frames(*setup.machine);
  drive_layout_ = machine::drive_layout_of(setup);
  info_.drive_layout = drive_layout_.get();
  // The machine in the machine-file format, plus its CAN layout: which signal drives which joint.
  nlohmann::ordered_json j = machine::machine_to_json(*setup.machine);
  nlohmann::ordered_json layout = nlohmann::ordered_json::array();
  // Which signal drives which joint: the decoder's resolution, the one answer to that.
  const auto resolved = machine::axis_decoder_of(setup);  // held: the decoder lives in it
  const machine::AxisDecoder& decoder = *resolved;
  for (std::size_t v = 0; v < decoder.bound().size(); ++v) {
    const machine::AxisDecoder::Bound& b = decoder.bound()[v];
    const can::Message& m = *b.message;
    const can::Signal* s = b.signal;
    layout.push_back(
        {{"joint", setup.machine->values[v].name},
         {"message", m.name},
         {"id", m.id},
         {"extended", m.extended},
         {"signal", s->name},
         {"start_bit", s->start_bit},
         {"length", s->length},
         {"byte_order", s->byte_order == can::ByteOrder::intel ? "little_endian" : "big_endian"},
         {"signed", s->value_type == can::ValueType::signed_integer},
         {"factor", s->factor},
         {"offset", s->offset},
         {"unit", s->unit},
         {"scale", b.scale},
         {"joint_offset", b.offset}});
  }
  j["can_layout"] = {{"dbc", setup.dbc_name}, {"axes", std::move(layout)}};
  machine_json_ = j.dump();
}

void Api::count_response(int status) {
  for (auto& [code, n] : responses_) {
    if (code == status) {
      ++n;
      return;
    }
  }
  responses_.emplace_back(status, 1);
}

bool Api::load_pose(std::uint64_t sequence) {
  return load_pose(sequence, default_frames_);
}

machine::PoseSolver& Api::solver_for(machine::FramePair frames) {
  auto it = std::find_if(solvers_.begin(), solvers_.end(), [&](const auto& s) {
    return s->frames().reference == frames.reference && s->frames().tool == frames.tool;
  });
  if (it == solvers_.end()) {
    if (solvers_.size() == kFrameSolvers) solvers_.pop_back();
    solvers_.insert(solvers_.begin(),
                    std::make_unique<machine::PoseSolver>(*setup_.machine, frames));
  } else {
    std::rotate(solvers_.begin(), it, it + 1);
  }
  return *solvers_.front();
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

bool Api::load_pose(std::uint64_t sequence, machine::FramePair frames) {
  if (!telemetry_.copy_pose(sequence, record_)) return false;
  for (std::size_t i = 0; i < record_.values.size(); ++i) {
    info_.samples[i] =
        machine::sample_info(record_.time_ns, record_.sample_times_ns[i], config_.stale_ms);
  }
  info_.sequence = record_.sequence;
  info_.time_ns = record_.time_ns;
  info_.skew_ns = record_.skew_ns;
  info_.tool_number = record_.tool_number;
  info_.tool_table = current_tools();
  if (drive_layout_) {
    info_.drives.assign(record_.drives.begin(), record_.drives.end());
    machine::apply_heartbeat_loss(info_);
  }
  std::copy(record_.rates.begin(), record_.rates.end(), info_.rates.begin());
  if (frames.reference == default_frames_.reference && frames.tool == default_frames_.tool) {
    // The transform and velocity are the data path's: only representations are derived here.
    machine::complete_pose(*setup_.machine, frames, record_.values, record_.T_reference_tool,
                           config_.euler_order, pose_);
    pose_.velocity = record_.velocity;
  } else {
    machine::PoseSolver& solver = solver_for(frames);
    if (const machine::ToolTable* t = current_tools())
      solver.set_tool(t->find(record_.tool_number));
    solver.solve(record_.values, record_.rates, config_.euler_order, pose_);
  }
  return true;
}

bool Api::render_pose(std::uint64_t sequence, std::string& out) {
  return render_pose(sequence, out, default_frames_);
}

bool Api::render_pose(std::uint64_t sequence, std::string& out, machine::FramePair frames) {
  if (!load_pose(sequence, frames)) return false;
  machine::append_live_pose_json(out, *setup_.machine, pose_, info_);
  return true;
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
    if (!render_pose(b.last_sequence, r.body, frames)) {
      return error_response(503, "no_pose", "no pose yet");
    }
    return r;
  }
  if (b.last_sequence != cached_sequence_) {
    cached_pose_.clear();
    if (!render_pose(b.last_sequence, cached_pose_)) {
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
    if (!render_pose(s, r.body, frames)) {  // overwritten while we read: stop at what is still held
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

bool Api::heartbeat_lost(std::size_t value, const DriveTelemetry& drives,
                         std::int64_t now_ns) const {
  if (!drive_layout_ || drive_layout_->node_of_value[value] < 0) return false;
  const auto k = static_cast<std::size_t>(drive_layout_->node_of_value[value]);
  return drives.nodes[k].heartbeat_lost(now_ns, drive_layout_->heartbeat_timeout_ms);
}

ApiResponse Api::axes() {
  const auto axes = telemetry_.axes();
  const DriveTelemetry drives = telemetry_.drives();
  const std::int64_t now = telemetry_.source_now_ns(steady_now());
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
    const bool stale = age_ms > config_.stale_ms || heartbeat_lost(i, drives, now);
    r.body += stale ? ",\"stale\":true" : ",\"stale\":false";
    r.body += ",\"updates\":" + std::to_string(a.updates);
    append_drive(r.body, i, drives, now);
    r.body += '}';
  }
  r.body += "}}";
  return r;
}

const machine::ToolTable* Api::current_tools() {
  if (!setup_.machine->tools) return nullptr;
  if (!setup_.tools) return &setup_.machine->tools->table;
  if (setup_.tools->version() != tool_table_version_) {
    tool_table_version_ = setup_.tools->version();
    tool_table_ = setup_.tools->table();
  }
  return tool_table_.get();
}

ApiResponse Api::machine() {
  ApiResponse r;
  if (const machine::ToolTable* t = current_tools();
      t && setup_.tools && machine_json_version_ != tool_table_version_) {
    // The table as written since: the saved copy loads with it.
    nlohmann::ordered_json j = nlohmann::ordered_json::parse(machine_json_);
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const machine::Tool& tool : t->tools) list.push_back(machine::tool_to_json(tool));
    j["tools"]["table"] = std::move(list);
    machine_json_ = j.dump();
    machine_json_version_ = tool_table_version_;
  }
  r.body = machine_json_;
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
  if (!b.empty && telemetry_.copy_pose(b.last_sequence, record_)) {
    tool.clear();
    machine::append_tool_json(tool, m, record_.tool_number, current_tools());
    tool.erase(0, std::string_view(",\"tool\":").size());
  }
  j["tool"] = nlohmann::ordered_json::parse(tool);
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const machine::Tool& tool_entry : current_tools()->tools)
    list.push_back(machine::tool_to_json(tool_entry));
  j["tools"] = std::move(list);
  ApiResponse r;
  r.body = j.dump();
  r.cache_control = "no-cache";
  return r;
}

Freshness Api::freshness() const {
  Freshness f;
  f.source = telemetry_.source_state().first;
  f.now_ns = telemetry_.source_now_ns(steady_now());
  const auto axes = telemetry_.axes();
  const DriveTelemetry drives = telemetry_.drives();
  for (std::size_t i = 0; i < axes.size(); ++i) {
    AxisFreshness a = AxisFreshness::fresh;
    if (axes[i].updates == 0) {
      a = AxisFreshness::missing;
    } else if (static_cast<double>(f.now_ns - axes[i].time_ns) / 1e6 > config_.stale_ms ||
               heartbeat_lost(i, drives, f.now_ns)) {
      a = AxisFreshness::stale;
    }
    f.axes.push_back(a);
  }
  return f;
}

ApiResponse Api::health() {
  const auto [state, detail] = telemetry_.source_state();
  const DriveTelemetry drives = telemetry_.drives();
  const Freshness fresh = freshness();
  const std::int64_t now = fresh.now_ns;
  const machine::Machine& m = *setup_.machine;
  bool all_fresh = true;
  std::string axes_json = "{";
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    const char* status = fresh.axes[i] == AxisFreshness::fresh   ? "fresh"
                         : fresh.axes[i] == AxisFreshness::stale ? "stale"
                                                                 : "missing";
    all_fresh = all_fresh && fresh.axes[i] == AxisFreshness::fresh;
    if (i) axes_json += ',';
    append_string(axes_json, m.values[i].name);
    axes_json += ":\"" + std::string(status) + "\"";
  }
  axes_json += '}';
  // CANopen: each node, and whether any is in trouble (heartbeat lost, not operational, an
  // active emergency, a drive in fault).
  std::string canopen_json;
  bool drives_ok = true;
  if (drive_layout_) {
    canopen_json = ",\"canopen\":{\"nodes\":{";
    for (std::size_t k = 0; k < drive_layout_->node_ids.size(); ++k) {
      const machine::DriveSample& d = drives.nodes[k];
      const bool lost = d.heartbeat_lost(now, drive_layout_->heartbeat_timeout_ms);
      drives_ok = drives_ok && !lost && !d.trouble();
      if (k) canopen_json += ',';
      canopen_json += '"' + std::to_string(drive_layout_->node_ids[k]) + "\":";
      machine::append_drive_json(canopen_json, drive_layout_->node_ids[k], d, now);
      canopen_json.pop_back();
      canopen_json += lost ? ",\"heartbeat_lost\":true}" : ",\"heartbeat_lost\":false}";
    }
    canopen_json += "},\"heartbeat_timeout_ms\":";
    append_number(canopen_json, drive_layout_->heartbeat_timeout_ms);
    canopen_json += '}';
  }
  // MQTT: degraded while the publisher is not connected.
  std::string mqtt_json;
  bool mqtt_ok = true;
  if (telemetry_.mqtt.enabled) {
    const MqttState ms = telemetry_.mqtt.state.load(std::memory_order_relaxed);
    mqtt_ok = ms == MqttState::connected;
    mqtt_json = ",\"mqtt\":{\"state\":\"";
    mqtt_json += ms == MqttState::connected    ? "connected"
                 : ms == MqttState::connecting ? "connecting"
                                               : "disconnected";
    mqtt_json += "\",\"broker\":";
    append_string(mqtt_json, telemetry_.mqtt.broker);
    mqtt_json += '}';
  }
  const bool down = state == can::SourceState::down || state == can::SourceState::missing;
  const bool ok = all_fresh && drives_ok && mqtt_ok && state == can::SourceState::up;
  const char* status = down ? "down" : ok ? "ok" : "degraded";
  ApiResponse r;
  r.status = down ? 503 : 200;
  r.body = "{\"status\":\"" + std::string(status) + "\",\"source\":{\"kind\":";
  append_string(r.body, config_.source_kind);
  r.body += ",\"name\":";
  append_string(r.body, config_.source_name);
  r.body += ",\"state\":\"" + std::string(can::to_string(state)) + "\",\"detail\":";
  append_string(r.body, detail);
  if (const std::string clock = telemetry_.timestamps(); !clock.empty()) {
    r.body += ",\"timestamps\":";  // one clock per source (docs/interface.md)
    append_string(r.body, clock);
  }
  r.body += "},\"axes\":" + axes_json + canopen_json + mqtt_json;
  if (!telemetry_.shdr_listen.empty()) {
    r.body += ",\"shdr\":{\"listen\":";
    append_string(r.body, telemetry_.shdr_listen);
    r.body += ",\"agents\":" + std::to_string(telemetry_.counters.shdr_agents.load()) + "}";
  }
  r.body += ",\"frames_dropped\":" + std::to_string(telemetry_.counters.frames_dropped.load());
  r.body += ",\"poses\":" + std::to_string(telemetry_.counters.poses.load()) + "}";
  return r;
}

ApiResponse Api::mtconnect_devices() {
  if (devices_xml_.empty()) {
    const std::string uuid = config_.mtconnect_uuid.empty() ? "toolpose-" + setup_.machine->name
                                                            : config_.mtconnect_uuid;
    const auto now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
    devices_xml_ = machine::mtconnect_devices_xml(*setup_.machine, drive_layout_.get(), uuid,
                                                  can::iso_time(now));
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
      render_metrics(telemetry_, responses_, drive_layout_.get(),
                     telemetry_.source_now_ns(steady_now()), setup_.machine->tools.has_value());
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
  return r;
}

}  // namespace toolpose::service
