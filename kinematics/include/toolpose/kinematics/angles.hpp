#pragma once
/// Angle units and trigonometry that is exact at quarter turns.
///
/// Every interface of toolpose speaks degrees; the kinematics library works in radians. The
/// helpers here keep the numbers users see exact where they can be: a joint at 90° gives a
/// rotation matrix of exact zeros and ones, not 6.1e-17, so `toolpose fk X=40 Y=5 C=90` prints
/// docs/interface.md's example pose digit for digit.

namespace toolpose::kinematics {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kHalfPi = kPi / 2;  // exact: halving a double is exact

/// Degrees to radians as `deg / 180 · π`: 90° becomes exactly the double nearest π/2.
constexpr double deg_to_rad(double angle_deg) {
  return angle_deg / 180.0 * kPi;
}

/// Radians to degrees as `rad / π · 180`: the double nearest π/2 becomes exactly 90°.
constexpr double rad_to_deg(double angle_rad) {
  return angle_rad / kPi * 180.0;
}

/// Wraps an angle in degrees into [−180, 180] exactly (std::remainder is exact).
double wrap_deg(double angle_deg);

/// Wraps an angle in radians into [−π, π].
double wrap_rad(double angle_rad);

/// Returns the angle equal to `angle_rad` modulo 2π that is nearest to `reference_rad`, for
/// continuous (unwrapped) axes.
double unwrap_near(double angle_rad, double reference_rad);

struct SinCos {
  double sin;
  double cos;
};

/// sin and cos together. For |angle| ≤ 2π the argument is reduced by quarter turns first, so the
/// doubles nearest 0, ±π/2, ±π give exactly 0 and ±1; elsewhere it is std::sin/std::cos.
SinCos sin_cos(double angle_rad);

}  // namespace toolpose::kinematics
