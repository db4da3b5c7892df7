#include "toolpose/service/documents.hpp"

#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::service {

using machine::append_number;
using machine::append_string;

HealthReport health_report(const PoseView& view, const Telemetry& telemetry,
                           const ApiConfig& config, const Sinks* sinks) {
  const auto [state, detail] = telemetry.source_state();
  const DriveTelemetry drives = telemetry.drives();
  const Freshness fresh = view.freshness();
  const std::int64_t now = fresh.now_ns;
  const machine::Machine& m = view.machine();
  const machine::DriveLayout* drive_layout = view.drive_layout();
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
  if (drive_layout) {
    canopen_json = ",\"canopen\":{\"nodes\":{";
    for (std::size_t k = 0; k < drive_layout->node_ids.size(); ++k) {
      const machine::DriveSample& d = drives.nodes[k];
      const bool lost = d.heartbeat_lost(now, drive_layout->heartbeat_timeout_ms);
      drives_ok = drives_ok && !lost && !d.trouble();
      if (k) canopen_json += ',';
      canopen_json += '"' + std::to_string(drive_layout->node_ids[k]) + "\":";
      machine::append_drive_json(canopen_json, drive_layout->node_ids[k], d, now);
      canopen_json.pop_back();
      canopen_json += lost ? ",\"heartbeat_lost\":true}" : ",\"heartbeat_lost\":false}";
    }
    canopen_json += "},\"heartbeat_timeout_ms\":";
    append_number(canopen_json, drive_layout->heartbeat_timeout_ms);
    canopen_json += '}';
  }
  // Each sink's member: a broker not connected degrades the service.
  std::string sinks_json;
  const bool sinks_ok = sinks == nullptr || sinks->append_health(sinks_json);
  const bool down = state == can::SourceState::down || state == can::SourceState::missing;
  const can::BusState bus = telemetry.counters.bus_state.load(std::memory_order_relaxed);
  const bool ok = all_fresh && drives_ok && sinks_ok && state == can::SourceState::up &&
                  bus == can::BusState::error_active;
  const char* status = down ? "down" : ok ? "ok" : "degraded";
  HealthReport r;
  r.http_status = down ? 503 : 200;
  r.status = status;
  r.body = "{\"status\":\"" + std::string(status) + "\",\"source\":{\"kind\":";
  append_string(r.body, config.source_kind);
  r.body += ",\"name\":";
  append_string(r.body, config.source_name);
  r.body += ",\"state\":\"" + std::string(can::to_string(state)) + "\",\"detail\":";
  append_string(r.body, detail);
  if (const std::string clock = telemetry.timestamps(); !clock.empty()) {
    r.body += ",\"timestamps\":";  // one clock per source (docs/interface.md)
    append_string(r.body, clock);
  }
  r.body += ",\"bus_state\":\"" + std::string(can::to_string(bus)) + '"';
  r.body += "},\"axes\":" + axes_json + canopen_json + sinks_json;
  r.body += ",\"frames_dropped\":" + std::to_string(telemetry.counters.frames_dropped.load());
  r.body += ",\"poses\":" + std::to_string(telemetry.counters.poses.load()) + "}";
  return r;
}

MachineDocument::MachineDocument(const machine::MachineSetup& setup) {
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
  json_ = j.dump();
}

const std::string& MachineDocument::json(PoseView& view) {
  if (const machine::ToolTable* t = view.current_tools();
      t && view.setup().tools && tools_version_ != view.tools_version()) {
    // The table as written since: the saved copy loads with it.
    nlohmann::ordered_json j = nlohmann::ordered_json::parse(json_);
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const machine::Tool& tool : t->tools) list.push_back(machine::tool_to_json(tool));
    j["tools"]["table"] = std::move(list);
    json_ = j.dump();
    tools_version_ = view.tools_version();
  }
  return json_;
}

}  // namespace toolpose::service
