#include "toolpose/kinematics/axis_angle.hpp"

#include <stdexcept>

#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/quaternion.hpp"
#include "toolpose/kinematics/rotation.hpp"

namespace toolpose::kinematics {

Eigen::Matrix3d rodrigues(const Eigen::Vector3d& axis, double angle_rad) {
  const double norm = axis.norm();
  if (!(norm > 0) || !std::isfinite(norm)) {
    throw std::invalid_argument("rodrigues: the rotation axis must be a finite non-zero vector");
  }
  const Eigen::Vector3d n = axis / norm;
  const Eigen::Matrix3d P = n * n.transpose();
  const auto [s, c] = sin_cos(angle_rad);
  return P + (Eigen::Matrix3d::Identity() - P) * c + skew(n) * s;
}

AxisAngle axis_angle_from_matrix(const Eigen::Matrix3d& R) {
  return axis_angle_from_quat(quat_from_matrix(R));
}

}  // namespace toolpose::kinematics
