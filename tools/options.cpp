#include "options.hpp"

#include "command.hpp"

namespace toolpose::tools {

void add_pose_forming_options(CLI::App& cmd, std::string& pose_on, double& cycle_timeout_ms) {
  cmd.add_option("--pose-on", pose_on,
                 "cycle: a pose per sampling cycle (every axis reported again, the bus fell "
                 "silent between bursts, or the cycle timed out); frame: a pose on every frame "
                 "that updates an axis; sync: a pose per SYNC period. Default: sync for CANopen "
                 "machines, else cycle")
      ->check(CLI::IsMember({"cycle", "frame", "sync"}));
  cmd.add_option(
         "--cycle-timeout", cycle_timeout_ms,
         "Frame time (ms) after which an open cycle is formed with silent axes' last values")
      ->capture_default_str();
}

void add_frame_options(CLI::App& cmd, std::string& reference, std::string& tool) {
  cmd.add_option("--reference", reference,
                 "Frame the pose is relative to (default: the machine's reference_frame)");
  cmd.add_option("--tool", tool, "Frame whose pose is given (default: the machine's tool_frame)");
}

std::shared_ptr<const machine::Machine> with_frames(std::shared_ptr<const machine::Machine> m,
                                                    const std::string& reference,
                                                    const std::string& tool) {
  if (reference.empty() && tool.empty() && m->tool_index >= 0) return m;
  try {
    return std::make_shared<const machine::Machine>(machine::with_frames(*m, reference, tool));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

machine::PipelineOptions pipeline_options_from(const std::string& pose_on, double cycle_timeout_ms,
                                               const std::string& euler_order) {
  try {
    machine::PipelineOptions p =
        machine::make_pipeline_options(pose_on, cycle_timeout_ms, euler_order);
    p.assembler.hold_first_frames = true;  // docs/interface.md, "The first frames are held"
    return p;
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

machine::PosePipeline make_pipeline(const machine::MachineSetup& setup,
                                    const machine::PipelineOptions& options) {
  try {
    return machine::PosePipeline(setup, options);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

}  // namespace toolpose::tools
