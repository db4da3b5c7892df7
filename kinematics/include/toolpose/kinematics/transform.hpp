#pragma once
/// Rigid transforms T = (R, p): x ↦ R·x + p.
///
/// Named by their frames, as everywhere in toolpose: T_a_b maps coordinates in frame b to
/// coordinates in frame a; its p is b's origin in a, the columns of its R are b's axes in a.
/// Then T_a_c = T_a_b · T_b_c and T_b_a = T_a_b⁻¹. Stored as a rotation and a translation
/// rather than a 4×4 matrix: composing costs 36 multiplications instead of 64.

#include <Eigen/Geometry>

namespace toolpose::kinematics {

struct Transform {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();

  static Transform identity() { return {}; }
  static Transform translation(const Eigen::Vector3d& p) {
    return {Eigen::Matrix3d::Identity(), p};
  }
  static Transform rotation(const Eigen::Matrix3d& R) { return {R, Eigen::Vector3d::Zero()}; }

  /// T_a_c = T_a_b · T_b_c.
  Transform operator*(const Transform& T_b_c) const { return {R * T_b_c.R, R * T_b_c.p + p}; }

  /// T_b_a from T_a_b: (Rᵀ, −Rᵀp).
  Transform inverse() const { return {R.transpose(), -(R.transpose() * p)}; }

  /// A point moves with the whole transform: R·x + p.
  Eigen::Vector3d apply_point(const Eigen::Vector3d& x) const { return R * x + p; }

  /// A free vector (direction, velocity) only rotates: R·v.
  Eigen::Vector3d apply_vector(const Eigen::Vector3d& v) const { return R * v; }

  /// The 4×4 homogeneous matrix [[R, p], [0, 1]].
  Eigen::Matrix4d matrix() const;

  /// True when rotations and translations agree entry by entry within `tolerance`.
  bool is_approx(const Transform& other, double tolerance) const;
};

}  // namespace toolpose::kinematics
