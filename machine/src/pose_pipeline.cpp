#include "toolpose/machine/pose_pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace toolpose::machine {

PipelineOptions make_pipeline_options(std::string_view pose_on, double cycle_timeout_ms,
                                      std::string_view euler_order) {
  PipelineOptions p;
  if (pose_on == "frame") {
    p.assembler.pose_on = PoseOn::frame;
  } else if (pose_on == "sync") {
    p.assembler.pose_on = PoseOn::sync;
  } else if (pose_on.empty()) {
    p.pose_on_default = true;
  } else if (pose_on != "cycle") {
    throw std::invalid_argument("--pose-on: expected cycle, frame or sync, got '" +
                                std::string(pose_on) + "'");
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

bool HeldChanges::heard(std::int64_t time_ns, std::int64_t value) {
  if (value == newest()) return false;  // the same value, repeated every cycle
  if (count_ == kCapacity) {            // more changes than poses: the oldest is settled
    settled_ = changes_[0].value;
    std::copy(changes_.begin() + 1, changes_.end(), changes_.begin());
    --count_;
  }
  changes_[count_++] = {time_ns, value};
  return true;
}

std::int64_t HeldChanges::take(std::int64_t time_ns) {
  std::size_t used = 0;
  while (used < count_ &&
         (time_ns == can::kNoTimestamp || changes_[used].time_ns == can::kNoTimestamp ||
          changes_[used].time_ns <= time_ns)) {
    settled_ = changes_[used++].value;
  }
  if (used) {
    std::copy(changes_.begin() + static_cast<std::ptrdiff_t>(used),
              changes_.begin() + static_cast<std::ptrdiff_t>(count_), changes_.begin());
    count_ -= used;
  }
  return settled_;
}

PipelineOptions resolve_pipeline_options(const MachineSetup& setup, PipelineOptions options) {
  if (options.pose_on_default && setup.canopen) options.assembler.pose_on = PoseOn::sync;
  if (options.assembler.pose_on == PoseOn::sync && !setup.machine->sync_cob_id) {
    throw std::invalid_argument(
        "--pose-on sync: the machine names no SYNC COB-ID (give \"can\": {\"dbc\": ..., "
        "\"sync_cob_id\": \"0x080\"})");
  }
  if (options.tool_number && !setup.machine->tools) {
    throw std::invalid_argument("--tool-number: machine '" + setup.machine->name +
                                "' has no tools (give \"tools\" in its machine file)");
  }
  return options;
}

namespace {

std::shared_ptr<const DriveLayout> layout_of(const MachineSetup& setup) {
  if (!setup.canopen) return nullptr;
  auto layout = std::make_shared<DriveLayout>();
  for (const can::CanopenNode& n : setup.canopen->nodes) layout->node_ids.push_back(n.id);
  layout->heartbeat_timeout_ms = setup.canopen->heartbeat_timeout_ms;
  for (const JointValue& v : setup.machine->values) {
    int index = -1;
    for (const AxisMapping& a : setup.machine->axes) {
      if (a.joint != v.name || a.node == 0) continue;
      for (std::size_t k = 0; k < layout->node_ids.size(); ++k) {
        if (layout->node_ids[k] == a.node) index = static_cast<int>(k);
      }
    }
    layout->node_of_value.push_back(index);
  }
  return layout;
}

}  // namespace

std::shared_ptr<const DriveLayout> drive_layout_of(const MachineSetup& setup) {
  return layout_of(setup);
}

PosePipeline::PosePipeline(const MachineSetup& setup, PipelineOptions options)
    : setup_(setup),
      options_(resolve_pipeline_options(setup, options)),
      decoder_(*axis_decoder_of(setup)),
      drive_layout_(layout_of(setup)),
      sync_cob_id_(setup.canopen ? std::nullopt : setup.machine->sync_cob_id),
      assembler_(setup.machine->values.size(), options_.assembler),
      solver_(*setup_.machine),
      rates_(*setup_.machine, options_.stale_ms),
      values_(setup.machine->values.size()) {
  info_.samples.resize(values_.size());
  info_.rates.resize(values_.size());
  if (setup_.canopen) {
    drives_.emplace(*setup_.canopen, *setup_.dbc);
    info_.drive_layout = drive_layout_.get();
    info_.drives.resize(setup_.canopen->nodes.size());
  }
  for (std::size_t v = 0; v < decoder_.velocity_bound().size(); ++v) {
    if (decoder_.velocity_bound()[v].message) {
      rates_.set_measured(static_cast<int>(v));
      have_rate_signals_ = true;
    }
  }
  for (const AxisDecoder::Bound& b : decoder_.bound()) {
    bool known = false;
    for (const auto& e : counters_.decode_errors_by_message)
      known = known || e.message == b.message;
    if (!known) counters_.decode_errors_by_message.push_back({b.message, 0});
  }
  pose_.values.reserve(values_.size());
  pose_.values_in_limits.reserve(values_.size());
  tool_from_can_ = decoder_.tool_bound().message != nullptr;
  tools_.settle(options_.tool_number.value_or(tool_from_can_ ? kNoToolYet : 0));
  reference_from_can_ = decoder_.reference_bound().message != nullptr;
  if (reference_from_can_) {
    const Machine& m = *setup_.machine;
    const auto& choices = m.channels[0].reference->frames;
    reference_solvers_.reserve(choices.size());
    for (const auto& c : choices)
      reference_solvers_.emplace_back(m, FramePair{c.frame_index, m.tool_index});
    references_.settle(choices.front().value);  // before the selector's first value
  }
  if (setup_.machine->tools) {
    board_ = setup_.tools;
    if (board_) {
      table_version_ = board_->version();
      table_ = board_->table();
    } else {  // a setup assembled by hand: the machine's own table, never changed
      table_ = std::shared_ptr<const ToolTable>(setup_.machine, &setup_.machine->tools->table);
    }
    info_.tool_table = table_.get();
  }
}

void PosePipeline::follow_board() {
  if (!board_) return;
  if (board_->version() != table_version_) {
    table_version_ = board_->version();
    table_ = board_->table();
    info_.tool_table = table_.get();
    solved_tool_ = kNoToolYet - 1;  // the same number may have another offset now
  }
  if (!tool_from_can_) {
    if (const auto n = board_->take_requested_tool()) tools_.settle(*n);
  }
}

void PosePipeline::tool_heard(std::int64_t time_ns, double value) {
  if (!(value >= 0 && value <= 2147483647.0) || value != std::floor(value)) {
    ++counters_.tool_errors;
    return;
  }
  if (tools_.heard(time_ns, static_cast<std::int32_t>(value))) ++counters_.tool_changes;
}

void PosePipeline::reference_heard(std::int64_t time_ns, double value) {
  const bool integral = value == std::floor(value) && std::abs(value) < 9.0e18;
  const std::int64_t v = integral ? static_cast<std::int64_t>(value) : kNotAValue;
  bool listed = false;
  for (const auto& c : setup_.machine->channels[0].reference->frames)
    listed = listed || c.value == v;
  if (!listed) ++counters_.reference_errors;
  if (references_.heard(time_ns, v)) ++counters_.reference_changes;
}

void PosePipeline::take_reference(std::int64_t time_ns) {
  const std::int64_t v = references_.take(time_ns);
  const auto& choices = setup_.machine->channels[0].reference->frames;
  for (std::size_t k = 0; k < choices.size(); ++k) {
    if (choices[k].value != v) continue;
    if (k != reference_choice_) {
      reference_choice_ = k;
      solved_tool_ = kNoToolYet - 1;  // the new solver has no tool yet
    }
    info_.reference_unknown = false;
    return;
  }
  info_.reference_unknown = true;  // the reference before, not valid
}

void PosePipeline::capture(const FormedPose& formed) {
  for (std::size_t i = 0; i < values_.size(); ++i) {
    const AxisState& a = formed.axes[i];
    values_[i] = a.value;
    info_.samples[i] = sample_info(formed.time_ns, a.time_ns, options_.stale_ms);
  }
  rates_.at_pose(formed.time_ns, formed.axes, info_.rates);
  follow_board();
  // The newest tool and reference heard at or before the pose's time (untimed frames: every one
  // heard).
  info_.tool_number = static_cast<std::int32_t>(tools_.take(formed.time_ns));
  if (reference_from_can_) take_reference(formed.time_ns);
  info_.sequence = formed.sequence;
  info_.time_ns = formed.time_ns;
  info_.skew_ns = formed.skew_ns;
  if (drives_) {
    std::copy(drives_->nodes().begin(), drives_->nodes().end(), info_.drives.begin());
    apply_heartbeat_loss(info_);
  }
  have_pose_ = true;
  pose_solved_ = false;
}

void PosePipeline::solve() {
  PoseSolver& solver = current_solver();
  if (info_.tool_number != solved_tool_ && table_) {
    solver.set_tool(table_->find(info_.tool_number));
    solved_tool_ = info_.tool_number;
  }
  solver.solve(values_, info_.rates, options_.euler_order, pose_);
  pose_solved_ = true;
}

std::string PosePipeline::unheard_axes() const {
  if (assembler_.all_seen()) return {};
  return "no pose: never heard " + unheard_axis_list();
}

std::string PosePipeline::unheard_axis_list() const {
  std::string out;
  bool first = true;
  const auto& bound = decoder_.bound();
  for (std::size_t k = 0; k < bound.size() && k < setup_.machine->values.size(); ++k) {
    if (assembler_.seen(k)) continue;
    if (!first) out += ", ";
    first = false;
    char id[16];
    const can::Message& m = *bound[k].message;
    std::snprintf(id, sizeof id, m.extended ? "0x%08X" : "0x%03X", m.id);
    out += setup_.machine->values[k].name + " (id " + id + ", signal " + m.name + "." +
           bound[k].signal->name + ")";
  }
  return out;
}

const Pose* PosePipeline::last_pose() {
  if (!have_pose_) return nullptr;
  if (!pose_solved_) solve();
  return &pose_;
}

}  // namespace toolpose::machine
