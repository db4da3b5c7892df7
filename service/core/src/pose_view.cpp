#include "toolpose/service/pose_view.hpp"

#include <algorithm>

#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::service {

std::int64_t steady_now_ns() {
  return can::SteadyClock().now_ns();
}

PoseView::PoseView(const machine::MachineSetup& setup, const Telemetry& telemetry, double stale_ms,
                   kinematics::EulerOrder euler_order)
    : setup_(setup), telemetry_(telemetry), stale_ms_(stale_ms), euler_order_(euler_order) {
  info_.samples.resize(setup.machine->values.size());
  info_.rates.resize(setup.machine->values.size());
  default_frames_ = machine::default_frames(*setup.machine);
  drive_layout_ = machine::drive_layout_of(setup);
  info_.drive_layout = drive_layout_.get();
}

bool PoseView::load(std::uint64_t sequence) {
  return load(sequence, default_frames_);
}

machine::PoseSolver& PoseView::solver_for(machine::FramePair frames) {
  auto it = std::find_if(solvers_.begin(), solvers_.end(), [&](const auto& s) {
    return s->frames().reference == frames.reference && s->frames().tool == frames.tool;
  });
  if (it == solvers_.end()) {
    if (solvers_.size() == kFrameSolvers) solvers_.pop_back();
    solvers_.insert(solvers_.begin(),
                    std::make_unique<machine::PoseSolver>(*setup_.machine, frames));
  } else {
    std::rotate(solvers_.begin(), it, it + 1);
  }
  return *solvers_.front();
}

bool PoseView::load(std::uint64_t sequence, machine::FramePair frames) {
  if (!telemetry_.copy_pose(sequence, record_)) return false;
  for (std::size_t i = 0; i < record_.values.size(); ++i) {
    info_.samples[i] = machine::sample_info(record_.time_ns, record_.sample_times_ns[i], stale_ms_);
  }
  info_.sequence = record_.sequence;
  info_.time_ns = record_.time_ns;
  info_.skew_ns = record_.skew_ns;
  info_.tool_number = record_.tool_number;
  info_.tool_table = current_tools();
  if (drive_layout_) {
    info_.drives.assign(record_.drives.begin(), record_.drives.end());
    machine::apply_heartbeat_loss(info_);
  }
  std::copy(record_.rates.begin(), record_.rates.end(), info_.rates.begin());
  if (frames.reference == default_frames_.reference && frames.tool == default_frames_.tool) {
    // The transform and velocity are the data path's: only representations are derived here.
    machine::complete_pose(*setup_.machine, frames, record_.values, record_.T_reference_tool,
                           euler_order_, pose_);
    pose_.velocity = record_.velocity;
  } else {
    machine::PoseSolver& solver = solver_for(frames);
    if (const machine::ToolTable* t = current_tools()) {
      solver.set_tool(t->find(record_.tool_number));
    }
    solver.solve(record_.values, record_.rates, euler_order_, pose_);
  }
  return true;
}

void PoseView::append_json(std::string& out) const {
  machine::append_live_pose_json(out, *setup_.machine, pose_, info_);
}

bool PoseView::render(std::uint64_t sequence, std::string& out) {
  return render(sequence, out, default_frames_);
}

bool PoseView::render(std::uint64_t sequence, std::string& out, machine::FramePair frames) {
  if (!load(sequence, frames)) return false;
  append_json(out);
  return true;
}

bool PoseView::heartbeat_lost(std::size_t value, const DriveTelemetry& drives,
                              std::int64_t now_ns) const {
  if (!drive_layout_ || drive_layout_->node_of_value[value] < 0) return false;
  const auto k = static_cast<std::size_t>(drive_layout_->node_of_value[value]);
  return drives.nodes[k].heartbeat_lost(now_ns, drive_layout_->heartbeat_timeout_ms);
}

Freshness PoseView::freshness() const {
  Freshness f;
  f.source = telemetry_.source_state().first;
  f.now_ns = telemetry_.source_now_ns(steady_now_ns());
  const auto axes = telemetry_.axes();
  const DriveTelemetry drives = telemetry_.drives();
  for (std::size_t i = 0; i < axes.size(); ++i) {
    AxisFreshness a = AxisFreshness::fresh;
    if (axes[i].updates == 0) {
      a = AxisFreshness::missing;
    } else if (static_cast<double>(f.now_ns - axes[i].time_ns) / 1e6 > stale_ms_ ||
               heartbeat_lost(i, drives, f.now_ns)) {
      a = AxisFreshness::stale;
    }
    f.axes.push_back(a);
  }
  return f;
}

const machine::ToolTable* PoseView::current_tools() {
  if (!setup_.machine->tools) return nullptr;
  if (!setup_.tools) return &setup_.machine->tools->table;
  if (setup_.tools->version() != tool_table_version_) {
    tool_table_version_ = setup_.tools->version();
    tool_table_ = setup_.tools->table();
  }
  return tool_table_.get();
}

}  // namespace toolpose::service
