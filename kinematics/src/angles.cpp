#include "toolpose/kinematics/angles.hpp"

#include <cmath>

namespace toolpose::kinematics {

double wrap_deg(double angle_deg) { return std::remainder(angle_deg, 360.0); }

double wrap_rad(double angle_rad) {
  // remainder against the double 2π is not exact, but within an ulp of the true wrap.
  return std::remainder(angle_rad, 2 * kPi);
}

double unwrap_near(double angle_rad, double reference_rad) {
  return reference_rad + wrap_rad(angle_rad - reference_rad);
}

SinCos sin_cos(double angle_rad) {
  if (!(std::abs(angle_rad) <= 2 * kPi)) {
    return {std::sin(angle_rad), std::cos(angle_rad)};
  }
  // Reduce by whole quarter turns. For |q| ≤ 4 the product q·(π/2) is exact (a power-of-two
  // multiple or 3·(π/2), computed by fma with one rounding), so the doubles nearest the quarter
  // turns reduce to exactly 0 and land on exact 0/±1 values.
  const double q = std::nearbyint(angle_rad / kHalfPi);
  const double r = std::fma(-q, kHalfPi, angle_rad);
  const double s = std::sin(r);
  const double c = std::cos(r);
  switch (static_cast<int>(q) & 3) {
    case 0: return {s, c};
    case 1: return {c, -s};
    case 2: return {-s, -c};
    default: return {-c, s};
  }
}

}  // namespace toolpose::kinematics
