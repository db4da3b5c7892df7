#include "sim_programs.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "toolpose/kinematics/angles.hpp"

namespace toolpose::tools {

namespace kin = toolpose::kinematics;

std::optional<SimProgram> parse_sim_program(std::string_view name) {
  if (name == "flat") return SimProgram::flat;
  if (name == "circle") return SimProgram::circle;
  if (name == "radial-drill") return SimProgram::radial_drill;
  if (name == "y-drill") return SimProgram::y_drill;
  if (name == "turn") return SimProgram::turn;
  if (name == "sweep") return SimProgram::sweep;
  if (name == "five-axis") return SimProgram::five_axis;
  return std::nullopt;
}

namespace {

// Drilling: which hole, and how far into its in-and-out stroke, at time t.
struct DrillPhase {
  int hole;
  double x_mm;
};

DrillPhase drill_phase(const ProgramParams& p, double duration_s, double t_s) {
  const int holes = std::max(1, p.holes);
  const double per_hole = duration_s / holes;
  const int hole = std::min(holes - 1, static_cast<int>(t_s / per_hole));
  const double u = std::clamp((t_s - hole * per_hole) / per_hole, 0.0, 1.0);  // 0..1 in the hole
  const double depth = u < 0.5 ? 2 * u : 2 * (1 - u);                         // in, then out
  return {hole, p.start_x_mm + (p.depth_x_mm - p.start_x_mm) * depth};
}

double fraction(double duration_s, double t_s) {
  return duration_s > 0 ? std::clamp(t_s / duration_s, 0.0, 1.0) : 1.0;
}

}  // namespace

Eigen::Vector3d program_tip(SimProgram program, const ProgramParams& p,
                            const kin::MillTurnGeometry& g, double duration_s, double t_s) {
  const double z = g.tip_offset.z();
  const double u = fraction(duration_s, t_s);
  switch (program) {
    case SimProgram::sweep:      // no tool path: the sweep drives the joints themselves
    case SimProgram::five_axis:  // five axes: sim_command.cpp places the tip itself
      return g.tip_offset;
    case SimProgram::flat:
      return {p.distance_mm, -p.length_mm / 2 + p.length_mm * u, z};
    case SimProgram::circle: {
      const double phi = 2 * kin::kPi * u;
      return {p.center_x_mm + p.radius_mm * std::cos(phi),
              p.center_y_mm + p.radius_mm * std::sin(phi), z};
    }
    case SimProgram::radial_drill:
    case SimProgram::y_drill: {
      const DrillPhase d = drill_phase(p, duration_s, t_s);
      const double y = program == SimProgram::y_drill ? p.offset_y_mm : 0.0;
      const double c = kin::deg_to_rad(360.0 * d.hole / std::max(1, p.holes));
      return kin::tool_tip_in_spindle(g, {d.x_mm, y, 0, c});
    }
    case SimProgram::turn: {
      const double c = kin::deg_to_rad(p.rpm * 6.0 * t_s);
      const double x = p.turn_x_mm + p.feed_mm_per_rev * p.rpm / 60.0 * t_s;
      return kin::tool_tip_in_spindle(g, {x, 0, 0, c});
    }
  }
  return Eigen::Vector3d::Zero();
}

AxisValues program_axes(SimProgram program, const ProgramParams& p, const kin::MillTurnGeometry& g,
                        double duration_s, double t_s, double previous_c_deg) {
  switch (program) {
    case SimProgram::radial_drill:
    case SimProgram::y_drill: {
      const DrillPhase d = drill_phase(p, duration_s, t_s);
      return {d.x_mm, program == SimProgram::y_drill ? p.offset_y_mm : 0.0,
              360.0 * d.hole / std::max(1, p.holes)};
    }
    case SimProgram::sweep:  // not an X/Y/C program (sim_command.cpp sweeps every value)
    case SimProgram::five_axis:
      return {};
    case SimProgram::turn:
      return {p.turn_x_mm + p.feed_mm_per_rev * p.rpm / 60.0 * t_s, 0, p.rpm * 6.0 * t_s};
    case SimProgram::flat:
    case SimProgram::circle: {
      const Eigen::Vector3d tip = program_tip(program, p, g, duration_s, t_s);
      const kin::MillTurnSolution s = kin::solve_polar(g, tip, kin::deg_to_rad(previous_c_deg));
      if (s.status == kin::IkStatus::unreachable) {
        throw std::invalid_argument("the program's path leaves the reach of X and C with Y = 0");
      }
      return {s.axes.x_mm, s.axes.y_mm, kin::rad_to_deg(s.axes.c_rad)};
    }
  }
  return {};
}

}  // namespace toolpose::tools
