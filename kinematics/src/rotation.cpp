#include "toolpose/kinematics/rotation.hpp"

#include <cmath>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "toolpose/kinematics/angles.hpp"

namespace toolpose::kinematics {

Eigen::Matrix3d rot_x(double angle_rad) {
  const auto [s, c] = sin_cos(angle_rad);
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, c, -s, 0, s, c;
  return R;
}

Eigen::Matrix3d rot_y(double angle_rad) {
  const auto [s, c] = sin_cos(angle_rad);
  Eigen::Matrix3d R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}

Eigen::Matrix3d rot_z(double angle_rad) {
  const auto [s, c] = sin_cos(angle_rad);
  Eigen::Matrix3d R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

Eigen::Matrix3d rot_axis(int axis, double angle_rad) {
  switch (axis) {
    case 0:
      return rot_x(angle_rad);
    case 1:
      return rot_y(angle_rad);
    default:
      return rot_z(angle_rad);
  }
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

RotationCheck check_rotation(const Eigen::Matrix3d& R, double tolerance) {
  if (!R.allFinite()) return RotationCheck::not_finite;
  const Eigen::Matrix3d E = R.transpose() * R - Eigen::Matrix3d::Identity();
  if (E.cwiseAbs().maxCoeff() > tolerance) return RotationCheck::not_orthogonal;
  // Orthogonal matrices have det ±1; anything near −1 is a reflection.
  if (std::abs(R.determinant() - 1.0) > tolerance) return RotationCheck::reflection;
  return RotationCheck::valid;
}

const char* to_string(RotationCheck check) {
  switch (check) {
    case RotationCheck::valid:
      return "valid";
    case RotationCheck::not_finite:
      return "not finite";
    case RotationCheck::not_orthogonal:
      return "not orthogonal (RᵀR ≠ I)";
    case RotationCheck::reflection:
      return "a reflection (det = −1)";
  }
  return "unknown";
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  // Flipping the axis of the smallest singular value turns the nearest orthogonal matrix into the
  // nearest rotation when UVᵀ is a reflection.
  const double sign = (U * V.transpose()).determinant() < 0 ? -1.0 : 1.0;
  return U * Eigen::Vector3d(1, 1, sign).asDiagonal() * V.transpose();
}

}  // namespace toolpose::kinematics
