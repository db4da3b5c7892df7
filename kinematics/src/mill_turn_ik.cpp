#include "toolpose/kinematics/mill_turn_ik.hpp"

#include <cmath>

#include "toolpose/kinematics/angles.hpp"

namespace toolpose::kinematics {
namespace {

// Rot_z(c)·p.
Eigen::Vector3d turn(double c_rad, const Eigen::Vector3d& p) {
  const auto [s, c] = sin_cos(c_rad);
  return {c * p.x() - s * p.y(), s * p.x() + c * p.y(), p.z()};
}

// X, Y, Z from the target turned into base coordinates; checks the height for machines without Z.
MillTurnSolution slides_for(const MillTurnGeometry& g, const Eigen::Vector3d& tip_base,
                            double c_rad) {
  MillTurnSolution s;
  s.axes.c_rad = c_rad;
  s.axes.x_mm = tip_base.x() - g.tip_offset.x();
  s.axes.y_mm = tip_base.y() - g.tip_offset.y();
  if (g.has_z) {
    s.axes.z_mm = tip_base.z() - g.tip_offset.z();
  } else if (std::abs(tip_base.z() - g.tip_offset.z()) > kHeightToleranceMm) {
    s.status = IkStatus::unreachable;
  }
  return s;
}

}  // namespace

MillTurnSolution solve_polar(const MillTurnGeometry& g, const Eigen::Vector3d& p_spindle,
                             double previous_c_rad) {
  const double r = std::hypot(p_spindle.x(), p_spindle.y());
  const double oy = g.tip_offset.y();
  if (r <= kPoleRadiusMm && std::abs(oy) <= kPoleRadiusMm) {
    // On the spindle axis every C reaches the target; keep the spindle where it is.
    MillTurnSolution s = slides_for(g, turn(previous_c_rad, p_spindle), previous_c_rad);
    s.axes.y_mm = 0;
    if (s.status == IkStatus::ok) s.status = IkStatus::pole;
    return s;
  }
  if (r < std::abs(oy)) {
    MillTurnSolution s;
    s.status = IkStatus::unreachable;
    s.axes.c_rad = previous_c_rad;
    return s;
  }
  // Turn the target onto the tool's line y = oy, on the +x side: base point (√(r² − oy²), oy).
  const double xs = std::sqrt(r * r - oy * oy);
  const double c = std::atan2(oy, xs) - std::atan2(p_spindle.y(), p_spindle.x());
  const double c_rad = unwrap_near(c, previous_c_rad);
  MillTurnSolution s = slides_for(g, {xs, oy, p_spindle.z()}, c_rad);
  s.axes.y_mm = 0;
  return s;
}

MillTurnSolution solve_for_c(const MillTurnGeometry& g, const Eigen::Vector3d& p_spindle,
                             double c_rad) {
  return slides_for(g, turn(c_rad, p_spindle), c_rad);
}

Eigen::Vector3d tool_tip_in_spindle(const MillTurnGeometry& g, const MillTurnAxes& axes) {
  const Eigen::Vector3d tip_base = g.tip_offset + Eigen::Vector3d(axes.x_mm, axes.y_mm, axes.z_mm);
  return turn(-axes.c_rad, tip_base);
}

}  // namespace toolpose::kinematics
