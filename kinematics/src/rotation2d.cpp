#include "toolpose/kinematics/rotation2d.hpp"

#include <cmath>

#include "toolpose/kinematics/angles.hpp"

namespace toolpose::kinematics {

Eigen::Matrix2d rotation2d_matrix(double angle_rad) {
  const auto [s, c] = sin_cos(angle_rad);
  Eigen::Matrix2d R;
  R << c, -s, s, c;
  return R;
}

std::complex<double> rotation2d_complex(double angle_rad) {
  const auto [s, c] = sin_cos(angle_rad);
  return {c, s};
}

std::complex<double> complex_from_rotation2d(const Eigen::Matrix2d& R) {
  return {R(0, 0), R(1, 0)};
}

Eigen::Matrix2d rotation2d_from_complex(std::complex<double> z) {
  Eigen::Matrix2d R;
  R << z.real(), -z.imag(), z.imag(), z.real();
  return R;
}

Eigen::Vector2d rotate2d(std::complex<double> z, const Eigen::Vector2d& p) {
  const std::complex<double> w = z * std::complex<double>(p.x(), p.y());
  return {w.real(), w.imag()};
}

double rotation2d_angle(const Eigen::Matrix2d& R) {
  return std::atan2(R(1, 0), R(0, 0));
}

}  // namespace toolpose::kinematics
