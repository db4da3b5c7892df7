#include "toolpose/machine/pose_pipeline.hpp"

namespace toolpose::machine {

PosePipeline::PosePipeline(const MachineSetup& setup, PipelineOptions options)
    : setup_(setup),
      options_(options),
      decoder_(*setup.machine, *setup.dbc),
      assembler_(setup.machine->values.size(), options.assembler),
      solver_(*setup_.machine),
      values_(setup.machine->values.size()) {
  info_.samples.resize(values_.size());
  pose_.values.reserve(values_.size());
  pose_.values_in_limits.reserve(values_.size());
}

void PosePipeline::solve(const FormedPose& formed) {
  for (std::size_t i = 0; i < values_.size(); ++i) {
    const AxisState& a = formed.axes[i];
    values_[i] = a.value;
    SampleInfo& s = info_.samples[i];
    s.time_ns = a.time_ns;
    s.age_ms = static_cast<double>(formed.time_ns - a.time_ns) / 1e6;
    s.stale = s.age_ms > options_.stale_ms;
  }
  info_.sequence = formed.sequence;
  info_.time_ns = formed.time_ns;
  info_.skew_ns = formed.skew_ns;
  solver_.solve(values_, options_.euler_order, pose_);
}

}  // namespace toolpose::machine
