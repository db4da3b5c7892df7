#pragma once
/// Rotation matrices: elementary rotations, the cross-product matrix, validity and projection.
///
/// Rotations are active and right-handed and act on column vectors: v' = R·v.

#include <Eigen/Core>

namespace toolpose::kinematics {

/// The elementary active rotations about the x, y and z axes (angle in radians).
Eigen::Matrix3d rot_x(double angle_rad);
Eigen::Matrix3d rot_y(double angle_rad);
Eigen::Matrix3d rot_z(double angle_rad);
/// Rotation about coordinate axis `axis` (0 = x, 1 = y, 2 = z).
Eigen::Matrix3d rot_axis(int axis, double angle_rad);

/// The cross-product matrix [v]×, so that [v]×·w = v × w.
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

/// Why a matrix is or is not a rotation.
enum class RotationCheck {
  valid,           ///< RᵀR = I and det R = +1 within the tolerance
  not_finite,      ///< an entry is NaN or infinite
  not_orthogonal,  ///< some entry of RᵀR − I exceeds the tolerance
  reflection,      ///< orthogonal, but det R = −1: a mirror image, not a rotation
};

/// Default tolerance on |RᵀR − I| entries and on |det R − 1|.
inline constexpr double kRotationTolerance = 1e-9;

/// Checks that R is a proper rotation: every entry of RᵀR − I and det R − 1 within `tolerance`.
RotationCheck check_rotation(const Eigen::Matrix3d& R, double tolerance = kRotationTolerance);

/// Short English reason for a check result ("valid", "not orthogonal", ...).
const char* to_string(RotationCheck check);

/// The rotation nearest to M in the Frobenius norm (U·diag(1, 1, det UVᵀ)·Vᵀ from the SVD
/// M = UΣVᵀ): brings a matrix that drifted through many products back onto SO(3).
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M);

}  // namespace toolpose::kinematics
