#include "toolpose/machine/pose_pipeline.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace toolpose::machine {

PipelineOptions make_pipeline_options(std::string_view pose_on, double cycle_timeout_ms,
                                      std::string_view euler_order) {
  PipelineOptions p;
  if (pose_on == "frame") {
    p.assembler.pose_on = PoseOn::frame;
  } else if (pose_on != "cycle") {
    throw std::invalid_argument("--pose-on: expected cycle or frame, got '" + std::string(pose_on) +
                                "'");
  }
  if (!(cycle_timeout_ms > 0) || !std::isfinite(cycle_timeout_ms) || cycle_timeout_ms > 1e9) {
    throw std::invalid_argument("--cycle-timeout: must be a positive number of milliseconds");
  }
  p.assembler.cycle_timeout_ns = static_cast<std::int64_t>(std::llround(cycle_timeout_ms * 1e6));
  auto order = kinematics::parse_euler_order(euler_order);
  if (!order)
    throw std::invalid_argument("--euler: unknown order '" + std::string(euler_order) + "'");
  p.euler_order = *order;
  return p;
}

PosePipeline::PosePipeline(const MachineSetup& setup, PipelineOptions options)
    : setup_(setup),
      options_(options),
      decoder_(*axis_decoder_of(setup)),
      assembler_(setup.machine->values.size(), options.assembler),
      solver_(*setup_.machine),
      values_(setup.machine->values.size()) {
  info_.samples.resize(values_.size());
  for (const AxisDecoder::Bound& b : decoder_.bound()) {
    bool known = false;
    for (const auto& e : counters_.decode_errors_by_message)
      known = known || e.message == b.message;
    if (!known) counters_.decode_errors_by_message.push_back({b.message, 0});
  }
  pose_.values.reserve(values_.size());
  pose_.values_in_limits.reserve(values_.size());
}

void PosePipeline::capture(const FormedPose& formed) {
  for (std::size_t i = 0; i < values_.size(); ++i) {
    const AxisState& a = formed.axes[i];
    values_[i] = a.value;
    info_.samples[i] = sample_info(formed.time_ns, a.time_ns, options_.stale_ms);
  }
  info_.sequence = formed.sequence;
  info_.time_ns = formed.time_ns;
  info_.skew_ns = formed.skew_ns;
  have_pose_ = true;
  pose_solved_ = false;
}

void PosePipeline::solve() {
  solver_.solve(values_, options_.euler_order, pose_);
  pose_solved_ = true;
}

const Pose* PosePipeline::last_pose() {
  if (!have_pose_) return nullptr;
  if (!pose_solved_) solve();
  return &pose_;
}

}  // namespace toolpose::machine
