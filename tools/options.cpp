#include "options.hpp"

#include <cmath>

#include "command.hpp"

namespace toolpose::tools {

void add_pose_forming_options(CLI::App& cmd, std::string& pose_on, double& cycle_timeout_ms) {
  cmd.add_option("--pose-on", pose_on,
                 "cycle: a pose per sampling cycle (every axis reported again, or the cycle "
                 "timed out); frame: a pose on every frame that updates an axis")
      ->check(CLI::IsMember({"cycle", "frame"}))
      ->capture_default_str();
  cmd.add_option("--cycle-timeout", cycle_timeout_ms,
                 "Frame time (ms) after which an open cycle is formed with silent axes' last values")
      ->capture_default_str();
}

machine::PipelineOptions pipeline_options_from(const std::string& pose_on, double cycle_timeout_ms,
                                               const std::string& euler_order) {
  machine::PipelineOptions p;
  p.assembler.pose_on = pose_on == "frame" ? machine::PoseOn::frame : machine::PoseOn::cycle;
  if (!(cycle_timeout_ms > 0) || !std::isfinite(cycle_timeout_ms) || cycle_timeout_ms > 1e9) {
    throw UsageError("--cycle-timeout: must be a positive number of milliseconds");
  }
  p.assembler.cycle_timeout_ns = static_cast<std::int64_t>(std::llround(cycle_timeout_ms * 1e6));
  auto order = kinematics::parse_euler_order(euler_order);
  if (!order) throw UsageError("--euler: unknown order '" + euler_order + "'");
  p.euler_order = *order;
  return p;
}

}  // namespace toolpose::tools
