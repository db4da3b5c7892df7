#pragma once
/// Inverse kinematics of a mill-turn machine's X, Y, Z slides and C spindle.
///
/// The structure: the spindle turns the workpiece about base z by C (T_base_spindle = Rot_z(C));
/// the slides move the tool tip along base x, y, z: tip_base = tip_offset + (X, Y, Z). A target
/// tool-tip point p in the spindle frame is therefore reached when Rot_z(C)·p = tip_offset + (X, Y,
/// Z).
///
/// Two solutions are offered:
/// - polar (milling with X and C only, Y = 0): C turns p onto the line y = offset_y, X is the
///   remaining radial distance. The pole (p on the spindle axis) leaves C free: it is kept at the
///   previous value.
/// - Y-axis, for a given C: X, Y, Z follow directly.
/// C is continuous: every solution is the one nearest (modulo 2π) to the previous C, so a path
/// never jumps at ±180°. Z is only solved when the machine has a Z slide; otherwise p.z must equal
/// the tool tip's height.

#include <Eigen/Geometry>

namespace toolpose::kinematics {

struct MillTurnGeometry {
  Eigen::Vector3d tip_offset = Eigen::Vector3d::Zero();  ///< tool tip in base at X = Y = Z = 0, mm
  bool has_z = false;                                    ///< the machine has a Z slide
};

struct MillTurnAxes {
  double x_mm = 0;
  double y_mm = 0;
  double z_mm = 0;
  double c_rad = 0;
};

enum class IkStatus {
  ok,
  pole,         ///< the target is on the spindle axis: C is free and was kept at the previous value
  unreachable,  ///< polar: radius below |offset_y|; or target height needs a Z slide
};

struct MillTurnSolution {
  IkStatus status = IkStatus::ok;
  MillTurnAxes axes;
};

/// Distance under which a target counts as on the spindle axis (mm).
inline constexpr double kPoleRadiusMm = 1e-9;
/// Tolerance on the target height for machines without Z (mm).
inline constexpr double kHeightToleranceMm = 1e-9;

/// Polar solution (Y = 0) for tool-tip target p_spindle; `previous_c_rad` picks the branch.
MillTurnSolution solve_polar(const MillTurnGeometry& g, const Eigen::Vector3d& p_spindle,
                             double previous_c_rad);

/// Y-axis solution for the given C (kept as given; it is the caller's continuous value).
MillTurnSolution solve_for_c(const MillTurnGeometry& g, const Eigen::Vector3d& p_spindle,
                             double c_rad);

/// Forward: the tool tip in the spindle frame for the given axes (the inverse of both solvers).
Eigen::Vector3d tool_tip_in_spindle(const MillTurnGeometry& g, const MillTurnAxes& axes);

}  // namespace toolpose::kinematics
