#pragma once
/// The documents more than one reader sends, made by no reader in particular: /healthz (also the
/// MQTT `health` topic) and the machine (`/api/v1/machine`, the MQTT `machine` topic).

#include <cstdint>
#include <string>

#include "toolpose/service/pose_view.hpp"
#include "toolpose/service/sink.hpp"

namespace toolpose::service {

/// What the readers of poses know of the service (the API, the sinks).
struct ApiConfig {
  double stale_ms = 500;
  std::string source_kind;  ///< "socketcan" or "replay"
  std::string source_name;
  std::string mtconnect_uuid;  ///< the Device's uuid; empty: toolpose-<machine name>
  kinematics::EulerOrder euler_order = kinematics::EulerOrder::ZYX;
};

/// /healthz (docs/interface.md, "Health"): `status` ok, degraded or down; 503 when down.
struct HealthReport {
  int http_status = 200;
  std::string status;
  std::string body;
};
/// The source, each axis's freshness, CANopen drives, then each sink's member (`sinks` may be
/// null: none).
HealthReport health_report(const PoseView& view, const Telemetry& telemetry,
                           const ApiConfig& config, const Sinks* sinks);

/// The machine in the machine-file format plus `can_layout` (which signal drives which joint);
/// with a tool table that writes change, the table as it is now, so that a saved copy loads.
class MachineDocument {
 public:
  explicit MachineDocument(const machine::MachineSetup& setup);
  const std::string& json(PoseView& view);

 private:
  std::string json_;
  std::uint64_t tools_version_ = 0;
};

}  // namespace toolpose::service
