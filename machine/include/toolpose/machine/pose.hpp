#pragma once
/// The tool pose relative to the reference frame, in every representation the interface shows.

#include <vector>

#include "toolpose/kinematics/axis_angle.hpp"
#include "toolpose/kinematics/euler.hpp"
#include "toolpose/kinematics/quaternion.hpp"
#include "toolpose/kinematics/transform.hpp"
#include "toolpose/kinematics/tree.hpp"
#include "toolpose/machine/machine.hpp"

namespace toolpose::machine {

struct Pose {
  kinematics::Transform T_reference_tool;
  kinematics::Quaternion quaternion;  ///< canonical sign
  Eigen::Vector3d euler_rad;
  kinematics::EulerOrder euler_order = kinematics::EulerOrder::ZYX;
  kinematics::AxisAngle axis_angle;
  std::vector<double> values;  ///< interface units, one per Machine::values entry
  std::vector<bool> values_in_limits;
  bool within_limits = true;  ///< all values within their limits

  /// The tool axis: the tool frame's z axis in the reference frame.
  Eigen::Vector3d tool_axis() const { return T_reference_tool.R.col(2); }
};

/// Computes poses for one machine along the reference → tool path of its tree (RelativePath);
/// repeated calls do not allocate (beyond the first sizing of the Pose's vectors).
class PoseSolver {
 public:
  explicit PoseSolver(const Machine& machine);

  /// The pose for joint values in interface units (one per Machine::values entry): the
  /// kinematics (the reference → tool transform), then complete_pose.
  void solve(std::span<const double> values, kinematics::EulerOrder order, Pose& pose);

  const Machine& machine() const { return machine_; }

 private:
  const Machine& machine_;
  kinematics::RelativePath path_;
  std::vector<double> q_;
};

/// Fills every representation of a pose whose transform is already known — the quaternion, the
/// Euler angles, axis–angle, the values and their limits — exactly as solve() does. Readers of a
/// stored pose use it, so that the kinematics run once per pose.
void complete_pose(const Machine& machine, std::span<const double> values,
                   const kinematics::Transform& T_reference_tool, kinematics::EulerOrder order,
                   Pose& pose);

}  // namespace toolpose::machine
