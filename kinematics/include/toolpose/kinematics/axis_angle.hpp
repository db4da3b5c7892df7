#pragma once
/// Axis–angle: a rotation by angle α about the unit axis n̂.
///
/// Rodrigues' form: R(n̂, α) = P + (I − P)·cos α + [n̂]×·sin α with P = n̂n̂ᵀ, the projector onto
/// the axis: the component along n̂ stays, the perpendicular part turns by α. R(n̂, α) = R(−n̂, −α).

#include <Eigen/Geometry>

namespace toolpose::kinematics {

struct AxisAngle {
  Eigen::Vector3d axis;  ///< unit vector
  double angle_rad;
};

/// Rodrigues' rotation matrix. `axis` must be non-zero; it is normalised here.
Eigen::Matrix3d rodrigues(const Eigen::Vector3d& axis, double angle_rad);

/// The axis and angle of rotation R, with the angle in [0, π] and the axis [0, 0, 1] when the
/// angle is 0. Goes through the quaternion (2·atan2(|v|, w)), which stays accurate as α → 0 and as
/// α → π, where the trace formula acos((tr R − 1)/2) loses half its digits. At α = π the axis sign
/// follows the canonical quaternion (first non-zero component positive).
AxisAngle axis_angle_from_matrix(const Eigen::Matrix3d& R);

}  // namespace toolpose::kinematics
