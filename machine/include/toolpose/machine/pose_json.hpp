#pragma once
/// The pose object (docs/interface.md, "Pose object"), written straight into a string buffer (no
/// DOM, no allocation once the buffer has grown): poses are the hot output of replay and the
/// service.
///
/// Numbers print in shortest round-trip form (std::to_chars), integral values with a trailing
/// `.0` as nlohmann::json does, and −0 as 0.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "toolpose/machine/drive_monitor.hpp"
#include "toolpose/machine/pose.hpp"

namespace toolpose::machine {

/// A double for nlohmann-built JSON: −0 becomes 0.
inline double json_number(double v) {
  return v + 0.0;
}

/// A 3-vector as a nlohmann JSON array.
nlohmann::ordered_json json_vector(const Eigen::Vector3d& v);

/// Appends a double in shortest round-trip form (`null` if not finite).
void append_number(std::string& out, double v);
/// Appends a JSON string literal with escaping.
void append_string(std::string& out, std::string_view s);

/// Per-axis sample information of a pose formed from CAN data.
struct SampleInfo {
  std::int64_t time_ns = 0;
  double age_ms = 0;
  bool stale = false;
};

/// A sample's age and staleness relative to its pose's time; neither is known (age NaN, printed
/// as null; not stale) when either time is can::kNoTimestamp.
SampleInfo sample_info(std::int64_t pose_time_ns, std::int64_t sample_time_ns, double stale_ms);

/// What a pose formed from CAN data adds to the geometry.
struct LivePoseInfo {
  std::uint64_t sequence = 0;
  std::int64_t time_ns = 0;  ///< of the newest sample
  std::int64_t skew_ns = 0;
  std::vector<SampleInfo> samples;  ///< one per Machine::values entry
  /// The joint rates the velocity was computed from (mm/s, deg/s; NaN unknown), one per value.
  std::vector<double> rates;
  /// CANopen machines: which node each value comes from, and each node's state at the pose
  /// (DriveLayout::node_ids order). Null and empty otherwise.
  const DriveLayout* drive_layout = nullptr;
  std::vector<DriveSample> drives;
  /// The active tool of the pose (docs/interface.md, "Tools"): 0 none, kNoToolYet before a
  /// machine's tool signal was first heard. Unused on machines without tools.
  std::int32_t tool_number = 0;
  /// The table the tool number is looked up in (the service's current one); null: the machine's.
  const ToolTable* tool_table = nullptr;
  /// A channel whose reference a signal picks (docs/interface.md, "Channels and buses"): the
  /// signal's value names no frame of the channel's; the pose is of the reference before, and not
  /// valid.
  bool reference_unknown = false;
};

/// Appends `,"tool":{...}` (or `,"tool":null`) for a machine with tools, nothing otherwise;
/// returns whether the tool lets the pose be valid (known, or 0). `table`: where the number is
/// looked up (null: the machine's table).
bool append_tool_json(std::string& out, const Machine& m, std::int32_t tool_number,
                      const ToolTable* table = nullptr);

/// The pose object's `valid`: within limits, no sample stale at the pose's time, on a machine
/// with tools a tool that is known (or 0), and a reference picked by a signal that is known.
bool live_pose_valid(const Machine& m, const Pose& pose, const LivePoseInfo& info);

/// Marks stale every sample whose node's heartbeat is lost at the pose's time.
void apply_heartbeat_loss(LivePoseInfo& info);

/// Appends `{"node", "nmt", "heartbeat_age_ms", "state", "statusword", "emcy"}` for a drive,
/// the heartbeat age taken at `now_ns` (docs/interface.md, "What the interfaces show").
void append_drive_json(std::string& out, unsigned node, const DriveSample& drive,
                       std::int64_t now_ns);

/// The pose object as `toolpose fk` prints it (no sequence or time; joints with value, unit and
/// within_limits; on a machine with tools the `tool` object of `tool_number`).
std::string fk_pose_json(const Machine& m, const Pose& pose, std::int32_t tool_number = 0);

/// Appends the full pose object for a pose formed from CAN data (docs/interface.md).
void append_live_pose_json(std::string& out, const Machine& m, const Pose& pose,
                           const LivePoseInfo& info);

}  // namespace toolpose::machine
