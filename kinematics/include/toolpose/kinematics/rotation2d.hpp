#pragma once
/// Rotations in the plane: the 2×2 matrix and the unit complex number e^{iα}.
///
/// Rotating a point (x, y) by α is the same as multiplying the complex number x + iy by
/// e^{iα} = cos α + i sin α: (x + iy)(cos α + i sin α) = (x cos α − y sin α) + i(x sin α + y cos
/// α), which are exactly the rows of the rotation matrix [[cos α, −sin α], [sin α, cos α]].
/// Composition is matrix product on one side and complex product on the other; angles add.

#include <complex>

#include <Eigen/Core>

namespace toolpose::kinematics {

/// The active rotation matrix for angle α (radians, counter-clockwise).
Eigen::Matrix2d rotation2d_matrix(double angle_rad);

/// The unit complex number e^{iα}.
std::complex<double> rotation2d_complex(double angle_rad);

/// The complex number of a 2D rotation matrix (its first column).
std::complex<double> complex_from_rotation2d(const Eigen::Matrix2d& R);

/// The rotation matrix of a unit complex number.
Eigen::Matrix2d rotation2d_from_complex(std::complex<double> z);

/// Rotates point p by the unit complex number z: the point as x + iy, multiplied by z.
Eigen::Vector2d rotate2d(std::complex<double> z, const Eigen::Vector2d& p);

/// The angle of a 2D rotation matrix in (−π, π].
double rotation2d_angle(const Eigen::Matrix2d& R);

}  // namespace toolpose::kinematics
