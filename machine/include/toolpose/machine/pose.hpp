#pragma once
/// The tool pose relative to the reference frame, in every representation the interface shows.

#include <optional>
#include <vector>

#include "toolpose/kinematics/axis_angle.hpp"
#include "toolpose/kinematics/euler.hpp"
#include "toolpose/kinematics/quaternion.hpp"
#include "toolpose/kinematics/transform.hpp"
#include "toolpose/kinematics/tree.hpp"
#include "toolpose/machine/machine.hpp"

namespace toolpose::machine {

/// Which pose of the tree: `tool` relative to `reference` (model frame indices).
struct FramePair {
  int reference = 0;
  int tool = 0;
};

/// The machine's default pair (its reference_frame and tool_frame).
inline FramePair default_frames(const Machine& m) {
  return {m.reference_index, m.tool_index};
}

/// The tool frame's motion relative to the reference frame, in reference coordinates
/// (docs/interface.md, "Velocity and feed"): J(q)·q̇.
struct PoseVelocity {
  Eigen::Vector3d linear_mm_s = Eigen::Vector3d::Zero();  ///< of the tool frame's origin
  Eigen::Vector3d angular_deg_s = Eigen::Vector3d::Zero();
  double feed_mm_min = 0;  ///< |linear| · 60
};
/// The velocity with its feed, the one place that derives it.
PoseVelocity make_velocity(const Eigen::Vector3d& linear_mm_s,
                           const Eigen::Vector3d& angular_deg_s);

struct Pose {
  FramePair frames;  ///< the pair this pose is of
  kinematics::Transform T_reference_tool;
  kinematics::Quaternion quaternion;  ///< canonical sign
  Eigen::Vector3d euler_rad;
  kinematics::EulerOrder euler_order = kinematics::EulerOrder::ZYX;
  kinematics::AxisAngle axis_angle;
  std::vector<double> values;  ///< interface units, one per Machine::values entry
  std::vector<bool> values_in_limits;
  bool within_limits = true;  ///< all values within their limits
  /// Known when every joint rate on the reference → tool path is (nullopt: `"velocity": null`).
  std::optional<PoseVelocity> velocity;

  /// The tool axis: the tool frame's z axis in the reference frame.
  Eigen::Vector3d tool_axis() const { return T_reference_tool.R.col(2); }
};

/// Computes poses for one machine along the reference → tool path of its tree (RelativePath);
/// repeated calls do not allocate (beyond the first sizing of the Pose's vectors). On a machine
/// with tools, a pair that ends at the tip frame is evaluated to the mount frame and the active
/// tool's constant transform applied after it (or, from the tip, its inverse before): the
/// velocity and Jacobian shifted to the tip (v + ω × r), so a tool costs a few products.
class PoseSolver {
 public:
  /// The machine's default frame pair, or `frames`.
  explicit PoseSolver(const Machine& machine);
  PoseSolver(const Machine& machine, FramePair frames);

  /// The pose for joint values in interface units (one per Machine::values entry): the
  /// kinematics (the reference → tool transform), then complete_pose. No velocity.
  void solve(std::span<const double> values, kinematics::EulerOrder order, Pose& pose);

  /// The same with the velocity from the joint rates (mm/s, deg/s, one per value; NaN where
  /// unknown): J·q̇ along the path, in one pass with the pose. The velocity is unknown when a
  /// rate of a value on the path is.
  void solve(std::span<const double> values, std::span<const double> rates,
             kinematics::EulerOrder order, Pose& pose);

  /// The Jacobian in interface units: 6 rows (vx, vy, vz in mm/s; wx, wy, wz in deg/s) by one
  /// column per Machine::values entry (per mm/s or deg/s). Returns the pose's transform.
  kinematics::Transform jacobian(std::span<const double> values,
                                 Eigen::Matrix<double, 6, Eigen::Dynamic>& J);

  /// The tool whose tip the tip frame is at from now on (docs/interface.md, "Tools"); nullptr:
  /// the mount frame (tool 0, an unknown tool, no tool yet — the start). One transform copied;
  /// nothing allocates or is rebuilt.
  void set_tool(const Tool* tool);

  const Machine& machine() const { return machine_; }
  FramePair frames() const { return frames_; }

 private:
  // Which end of the pair is the tip frame (the path then runs to the mount frame instead).
  enum class TipEnd : unsigned char { none, tool, reference, both };
  static TipEnd tip_end(const Machine& m, FramePair frames);
  static FramePair path_frames(const Machine& m, FramePair frames);
  kinematics::Transform with_tip(const kinematics::Transform& T) const;
  void shift_twist(const kinematics::Transform& T_path, kinematics::Twist& twist) const;

  const Machine& machine_;
  FramePair frames_;
  TipEnd tip_end_;
  kinematics::Transform T_tool_;  // mount → tip of the active tool (identity: none)
  bool tool_rotates_ = false;
  kinematics::RelativePath path_;
  std::vector<double> q_;
  std::vector<double> q_rate_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_q_;
};

/// The velocity of a pose from the path's twist (rad/s → deg/s, feed).
PoseVelocity pose_velocity(const kinematics::Twist& twist);

/// Fills every representation of a pose whose transform is already known — the quaternion, the
/// Euler angles, axis–angle, the values and their limits — exactly as solve() does. Readers of a
/// stored pose use it, so that the kinematics run once per pose.
/// `frames` is the pair the transform is of; the velocity is left as it is.
void complete_pose(const Machine& machine, FramePair frames, std::span<const double> values,
                   const kinematics::Transform& T_reference_tool, kinematics::EulerOrder order,
                   Pose& pose);

}  // namespace toolpose::machine
