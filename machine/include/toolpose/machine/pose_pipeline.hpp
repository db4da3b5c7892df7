#pragma once
/// The CAN frame → pose path shared by `toolpose replay` and `toolposed`: decode the machine's
/// axes, form poses (docs/interface.md, "When a pose is formed"), compute the kinematics. Every
/// frame is counted as decoded, unmapped or a decode error (per message, in counters made up
/// front). Nothing on this path allocates once the first pose has been formed — decode errors
/// included — and there is no virtual call: the pose callback is a template parameter.

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "toolpose/can/frame.hpp"
#include "toolpose/kinematics/euler.hpp"
#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/machine/drive_monitor.hpp"
#include "toolpose/machine/joint_rates.hpp"
#include "toolpose/machine/pose.hpp"
#include "toolpose/machine/pose_assembler.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::machine {

struct FrameCounters {
  std::uint64_t frames = 0;
  std::uint64_t decoded = 0;
  std::uint64_t unmapped = 0;
  std::uint64_t decode_errors = 0;
  std::uint64_t poses = 0;
  std::uint64_t sync_frames = 0;  ///< SYNC frames (machines with a SYNC COB-ID)
  /// Tool-number samples that are no tool number (negative, fractional, above 2^31 − 1): not
  /// used, the tool stays as it was (docs/interface.md, "Tools").
  std::uint64_t tool_errors = 0;
  std::uint64_t tool_changes = 0;  ///< tool numbers heard that differ from the one before
  /// Samples of a channel's reference selector whose value names none of its frames
  /// (docs/interface.md, "Channels and buses"): the poses are not valid while it holds.
  std::uint64_t reference_errors = 0;
  std::uint64_t reference_changes = 0;  ///< selector values heard that differ from the one before
  /// One counter per message that carries axes (only those can fail to decode), made when the
  /// pipeline is built.
  struct MessageErrors {
    const can::Message* message;
    std::uint64_t count;
  };
  std::vector<MessageErrors> decode_errors_by_message;
};

/// Values of a state signal — the active tool, the signal that picks a channel's reference —
/// heard and not yet used by a pose, oldest first: a pose takes the newest heard at or before its
/// time, so one heard after its newest sample waits for the next pose. Fixed capacity: more
/// changes than poses settle the oldest. Allocates nothing.
class HeldChanges {
 public:
  explicit HeldChanges(std::int64_t settled = 0) : settled_(settled) {}
  /// The newest value heard, or the settled one when none is pending.
  std::int64_t newest() const { return count_ ? changes_[count_ - 1].value : settled_; }
  /// The value before the pending changes (set from elsewhere: --tool-number, HTTP).
  void settle(std::int64_t value) { settled_ = value; }
  /// A value heard at `time_ns`; false when it repeats the newest (no change).
  bool heard(std::int64_t time_ns, std::int64_t value);
  /// Settles every change heard at or before `time_ns` (untimed frames: every one) and returns
  /// the settled value.
  std::int64_t take(std::int64_t time_ns);

 private:
  struct Change {
    std::int64_t time_ns;
    std::int64_t value;
  };
  static constexpr std::size_t kCapacity = 8;
  std::array<Change, kCapacity> changes_{};
  std::size_t count_ = 0;
  std::int64_t settled_;
};

struct PipelineOptions {
  AssemblerOptions assembler;
  /// No --pose-on given: sync for CANopen machines, else assembler.pose_on (docs/interface.md,
  /// "Poses formed on SYNC").
  bool pose_on_default = false;
  kinematics::EulerOrder euler_order = kinematics::EulerOrder::ZYX;
  double stale_ms = 500;  ///< an axis sample older than this (relative to the pose) is stale
  /// --tool-number: the active tool of a machine whose tools name no `active` source (default
  /// 0), or the tool before the first tool number heard (default: none yet).
  std::optional<std::int32_t> tool_number;
};

/// Options from their command-line spelling: pose_on "cycle", "frame", "sync" or "" (the
/// machine's default), the cycle timeout in ms, an Euler order name. Throws
/// std::invalid_argument naming the option at fault.
PipelineOptions make_pipeline_options(std::string_view pose_on, double cycle_timeout_ms,
                                      std::string_view euler_order = "ZYX");

/// Which node each value of a CANopen machine comes from; nullptr for other machines.
std::shared_ptr<const DriveLayout> drive_layout_of(const MachineSetup& setup);

/// The options as a pipeline for `setup` uses them: the machine's default --pose-on resolved
/// (sync for CANopen machines). Throws std::invalid_argument for --pose-on sync on a machine
/// without a SYNC COB-ID, and for --tool-number on a machine without tools.
PipelineOptions resolve_pipeline_options(const MachineSetup& setup, PipelineOptions options);

class PosePipeline {
 public:
  /// Throws std::invalid_argument for --pose-on sync on a machine without a SYNC COB-ID.
  PosePipeline(const MachineSetup& setup, PipelineOptions options);

  /// Feeds one frame. `on_pose(const Pose&, const LivePoseInfo&)` is called for each pose formed.
  template <class OnPose>
  void on_frame(const can::CanFrame& frame, OnPose&& on_pose);

  /// Feeds one frame for an output that shows only the last pose (`toolpose replay --format
  /// summary`): poses are formed, numbered and counted exactly as above, but their geometry is
  /// computed only when last_pose() asks for it.
  void on_frame(const can::CanFrame& frame) { on_frame(frame, Unsolved{}); }
  /// End of input for the callback-less form.
  void finish() { finish(Unsolved{}); }
  /// The last pose formed, its geometry computed now if it was formed unsolved; nullptr before
  /// the first pose.
  const Pose* last_pose();
  const LivePoseInfo& last_info() const { return info_; }

  /// Live sources: time passes without frames (closes a timed-out cycle).
  template <class OnPose>
  void advance_to(std::int64_t t_ns, OnPose&& on_pose) {
    assembler_.advance_to(t_ns, [&](const FormedPose& p) { emit(p, on_pose); });
  }

  /// End of input: forms the open cycle.
  template <class OnPose>
  void finish(OnPose&& on_pose) {
    assembler_.finish([&](const FormedPose& p) { emit(p, on_pose); });
  }
  /// An input that stops at an error: the poses of the frames still held (PoseAssembler::end_hold).
  template <class OnPose>
  void end_hold(OnPose&& on_pose) {
    assembler_.end_hold([&](const FormedPose& p) { emit(p, on_pose); });
  }
  void end_hold() { end_hold(Unsolved{}); }

  const FrameCounters& counters() const { return counters_; }
  /// Why no pose has been formed yet: "" once every axis has been heard, else `no pose: never
  /// heard q4 (id 0x184, signal Q4_AXIS.q4_ActualPosition), ...` naming each silent axis and the
  /// frame it waits for (docs/interface.md, "Axes never heard").
  std::string unheard_axes() const;
  /// The axes of unheard_axes() alone: `q4 (id 0x184, signal Q4_AXIS.q4_ActualPosition), ...`.
  std::string unheard_axis_list() const;
  const PoseAssembler& assembler() const { return assembler_; }
  /// A CANopen machine's drive states; nullptr for other machines.
  const DriveMonitor* drives() const { return drives_ ? &*drives_ : nullptr; }
  /// Which node each value comes from (CANopen machines), else nullptr.
  const std::shared_ptr<const DriveLayout>& drive_layout() const { return drive_layout_; }
  const AxisDecoder& decoder() const { return decoder_; }
  const Machine& machine() const { return *setup_.machine; }

  /// The active tool from now on, for a machine whose tool comes from no signal (--tool-number,
  /// HTTP): poses formed after the call use it.
  void set_tool_number(std::int32_t number) { tools_.settle(number); }
  /// The newest tool number heard or set (kNoToolYet before a tool signal's first frame).
  std::int32_t tool_number() const { return static_cast<std::int32_t>(tools_.newest()); }

 private:
  /// The callback of the callback-less forms: the pose is captured, not solved.
  struct Unsolved {};

  template <class OnPose>
  void emit(const FormedPose& formed, OnPose& on_pose);
  void capture(const FormedPose& formed);  // values_ and info_ of the pose
  void solve();                            // pose_ from values_
  void tool_heard(std::int64_t time_ns, double value);
  void reference_heard(std::int64_t time_ns, double value);
  void take_reference(std::int64_t time_ns);  // the pose's reference, from the selector
  PoseSolver& current_solver() {
    return reference_solvers_.empty() ? solver_ : reference_solvers_[reference_choice_];
  }
  HeldChanges tools_;             // the tool numbers heard, and the one before them
  std::int32_t solved_tool_ = 0;  // the tool the current solver has
  bool tool_from_can_ = false;
  // A channel whose reference a signal picks: a solver per frame it names (reference_choice_
  // the one in use), the selector's values as heard (kNotAValue: not an integer).
  static constexpr std::int64_t kNotAValue = std::numeric_limits<std::int64_t>::min();
  bool reference_from_can_ = false;
  HeldChanges references_;
  std::vector<PoseSolver> reference_solvers_;
  std::size_t reference_choice_ = 0;
  // The service's tool table and requested tool (null: the machine's table, --tool-number only).
  std::shared_ptr<ToolBoard> board_;
  std::shared_ptr<const ToolTable> table_;  // the table poses use now
  std::uint64_t table_version_ = 0;
  void follow_board();  // a changed table or a requested tool, once per pose

  MachineSetup setup_;
  PipelineOptions options_;
  AxisDecoder decoder_;
  std::optional<DriveMonitor> drives_;
  std::shared_ptr<const DriveLayout> drive_layout_;
  std::optional<std::uint32_t> sync_cob_id_;  // DBC machines with can.sync_cob_id
  PoseAssembler assembler_;
  PoseSolver solver_;
  JointRates rates_;
  bool have_rate_signals_ = false;
  FrameCounters counters_;
  std::array<AxisSample, kMaxSamplesPerFrame> samples_{};
  std::vector<double> values_;
  Pose pose_;
  LivePoseInfo info_;
  bool have_pose_ = false;
  bool pose_solved_ = false;  // pose_ matches values_
};

template <class OnPose>
void PosePipeline::on_frame(const can::CanFrame& frame, OnPose&& on_pose) {
  ++counters_.frames;
  auto cb = [&](const FormedPose& p) { emit(p, on_pose); };
  bool sync = false;
  bool read_by_drives = false;  // a CANopen frame the drive monitor used: decoded, not unmapped
  if (drives_) {
    sync = drives_->on_frame(frame) == can::CanopenKind::sync;
    read_by_drives = drives_->last_frame_read();
  } else if (sync_cob_id_) {
    sync = frame.id == *sync_cob_id_ && !frame.extended && !frame.remote && !frame.error;
    read_by_drives = sync;
  }
  if (sync) {
    ++counters_.sync_frames;
    assembler_.sync(frame.timestamp_ns, cb);
  }
  std::size_t n = 0;
  switch (decoder_.decode(frame, samples_, n)) {
    case FrameClass::decoded:
      ++counters_.decoded;
      break;
    case FrameClass::unmapped:
      ++(read_by_drives ? counters_.decoded : counters_.unmapped);
      break;
    case FrameClass::decode_error: {
      ++counters_.decode_errors;
      for (auto& e : counters_.decode_errors_by_message) {
        if (e.message->id == frame.id && e.message->extended == frame.extended) ++e.count;
      }
      break;
    }
  }
  // Velocity signals give rates, not values: they go to the rates; the tool number is a state;
  // the rest go to the assembler.
  if (have_rate_signals_ || tool_from_can_ || reference_from_can_) {
    std::size_t kept = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (samples_[k].rate) {
        rates_.measured(samples_[k].axis, samples_[k].value, frame.timestamp_ns);
      } else if (samples_[k].tool) {
        tool_heard(frame.timestamp_ns, samples_[k].value);
      } else if (samples_[k].reference) {
        reference_heard(frame.timestamp_ns, samples_[k].value);
      } else {
        samples_[kept++] = samples_[k];
      }
    }
    n = kept;
  }
  if (n == 0) {
    assembler_.advance_to(frame.timestamp_ns, cb);
  } else {
    assembler_.add_frame(frame.timestamp_ns, std::span<const AxisSample>(samples_.data(), n), cb);
  }
}

template <class OnPose>
void PosePipeline::emit(const FormedPose& formed, OnPose& on_pose) {
  capture(formed);
  ++counters_.poses;
  if constexpr (!std::is_same_v<std::decay_t<OnPose>, Unsolved>) {
    solve();
    on_pose(static_cast<const Pose&>(pose_), static_cast<const LivePoseInfo&>(info_));
  }
}

}  // namespace toolpose::machine
