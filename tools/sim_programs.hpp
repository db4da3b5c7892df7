#pragma once
/// Machining programs for `toolpose sim`: the tool-tip path in the spindle frame over time, turned
/// into X, Y, C axis values through the mill-turn inverse kinematics.
///
/// | program      | what the tool tip does (spindle frame)                                      |
/// |--------------|-----------------------------------------------------------------------------|
/// | flat         | mills a flat with X and C only: a straight line x = distance, y from        |
/// |              | −length/2 to +length/2                                                      |
/// | circle       | one revolution on a circle of `radius` about (center_x, center_y), X and C  |
/// | radial-drill | C indexed to `holes` equal angles; at each, X feeds from start_x to depth_x |
/// |              | and back                                                                    |
/// | y-drill      | as radial-drill, but off-centre: Y = offset_y (holes parallel to a radius)   |
/// | turn         | C spins at `rpm`; X at turn_x, feeding by `feed` mm per revolution          |
/// | sweep        | any machine, no IK: every movable value at once, limited ones from lower to |
/// |              | upper and back on a cosine, unlimited angles turning once, unlimited       |
/// |              | lengths 0 → 100 mm → 0, quaternions a turn about z                          |

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "toolpose/kinematics/mill_turn_ik.hpp"

namespace toolpose::tools {

enum class SimProgram { flat, circle, radial_drill, y_drill, turn, sweep, five_axis };

std::optional<SimProgram> parse_sim_program(std::string_view name);

struct ProgramParams {
  double distance_mm = 20;  ///< flat: distance of the flat from the spindle axis
  double length_mm = 30;    ///< flat: length of the flat
  double radius_mm = 10;    ///< circle
  double center_x_mm = 25;  ///< circle: centre in the spindle frame
  double center_y_mm = 0;
  int holes = 4;                 ///< drills
  double start_x_mm = 40;        ///< drills: X before and after each hole
  double depth_x_mm = 15;        ///< drills: X at the bottom of each hole
  double offset_y_mm = 10;       ///< y-drill
  double rpm = 600;              ///< turn
  double turn_x_mm = 30;         ///< turn: X at the start
  double feed_mm_per_rev = 0;    ///< turn: X change per revolution
  double helix_radius_mm = 40;   ///< five-axis: radius of the helix on the part
  double helix_z_start_mm = 60;  ///< five-axis: tool tip along the spindle axis, at the start
  double helix_z_end_mm = 20;    ///< five-axis: and at the end
  double tilt_deg = 30;          ///< five-axis: B swings ±tilt
};

/// Axis values in interface units.
struct AxisValues {
  double x_mm = 0;
  double y_mm = 0;
  double c_deg = 0;
};

/// The programmed axis values at time t (s) of a program lasting `duration_s`. `previous_c_deg`
/// keeps C continuous (the previous sample's value). Throws std::invalid_argument when the
/// parameters put the tool out of reach (e.g. a flat through the spindle axis).
AxisValues program_axes(SimProgram program, const ProgramParams& params,
                        const kinematics::MillTurnGeometry& geometry, double duration_s, double t_s,
                        double previous_c_deg);

/// The programmed tool-tip point in the spindle frame at time t (for tests and checks).
Eigen::Vector3d program_tip(SimProgram program, const ProgramParams& params,
                            const kinematics::MillTurnGeometry& geometry, double duration_s,
                            double t_s);

}  // namespace toolpose::tools
