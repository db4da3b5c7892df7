#pragma once
/// One history entry as readers see it (docs/architecture.md, "Sinks"): the pose with its
/// representations, each value's sample info, the tool and drives, the axes' freshness now. Owned
/// by no reader: the HTTP API, the event streams and every sink (MQTT, SHDR, Sparkplug) each hold
/// one on their own thread and print from it what they send.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "toolpose/machine/pose.hpp"
#include "toolpose/machine/pose_pipeline.hpp"
#include "toolpose/service/telemetry.hpp"

namespace toolpose::service {

enum class AxisFreshness { fresh, stale, missing };

/// Each axis as /healthz judges it now (on the source's clock): never seen, older than the stale
/// time or its drive's heartbeat lost, or fresh.
struct Freshness {
  can::SourceState source = can::SourceState::missing;
  std::int64_t now_ns = 0;
  std::vector<AxisFreshness> axes;
};

/// The steady clock in ns, the one the source's clock is extrapolated from.
std::int64_t steady_now_ns();

class PoseView {
 public:
  PoseView(const machine::MachineSetup& setup, const Telemetry& telemetry, double stale_ms,
           kinematics::EulerOrder euler_order = kinematics::EulerOrder::ZYX);

  /// Loads history entry `sequence` (of `frames`, default the machine's pair): the data path's
  /// transform and velocity for the machine's pair (only the representations are derived here),
  /// another pair evaluated from the stored values and rates. False when the history no longer
  /// holds it.
  bool load(std::uint64_t sequence);
  bool load(std::uint64_t sequence, machine::FramePair frames);
  const machine::Pose& pose() const { return pose_; }
  const machine::LivePoseInfo& info() const { return info_; }

  /// The pose object of the loaded entry (docs/interface.md, "Pose object"), appended.
  void append_json(std::string& out) const;
  /// load() then append_json(); false when the history no longer holds it.
  bool render(std::uint64_t sequence, std::string& out);
  bool render(std::uint64_t sequence, std::string& out, machine::FramePair frames);

  /// The axes' freshness now.
  Freshness freshness() const;
  /// Value `value`'s drive has lost its heartbeat at `now_ns` (CANopen machines).
  bool heartbeat_lost(std::size_t value, const DriveTelemetry& drives, std::int64_t now_ns) const;

  const machine::MachineSetup& setup() const { return setup_; }
  const machine::Machine& machine() const { return *setup_.machine; }
  machine::FramePair default_frames() const { return default_frames_; }
  /// The drive layout of a CANopen machine, else null.
  const machine::DriveLayout* drive_layout() const { return drive_layout_.get(); }
  /// The tool table poses use now: the service's (it changes with writes), null without tools.
  const machine::ToolTable* current_tools();
  /// The version of current_tools()'s table (changes with each write).
  std::uint64_t tools_version() const { return tool_table_version_; }
  double stale_ms() const { return stale_ms_; }

 private:
  machine::PoseSolver& solver_for(machine::FramePair frames);
  static constexpr std::size_t kFrameSolvers = 8;

  machine::MachineSetup setup_;
  const Telemetry& telemetry_;
  double stale_ms_;
  kinematics::EulerOrder euler_order_;
  machine::Pose pose_;
  machine::LivePoseInfo info_;
  std::shared_ptr<const machine::DriveLayout> drive_layout_;
  PoseHistory::Record record_;
  machine::FramePair default_frames_;
  std::vector<std::unique_ptr<machine::PoseSolver>> solvers_;  // most recently used first
  std::shared_ptr<const machine::ToolTable> tool_table_;
  std::uint64_t tool_table_version_ = ~std::uint64_t{0};
};

}  // namespace toolpose::service
