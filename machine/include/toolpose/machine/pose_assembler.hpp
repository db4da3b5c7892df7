#pragma once
/// When a pose is formed (docs/interface.md, "When a pose is formed"): axis samples arrive in
/// separate frames; a pose must not mix a new X with a C from an older sampling cycle.
///
/// - cycle (default): a pose is formed when every axis has reported again since the previous
///   pose; when some axes stay silent, once `cycle_timeout` of frame time has passed since the
///   first report of the open cycle (silent axes keep their last value). An axis that reports a
///   second time in an open cycle belongs to the next cycle, so the open one is formed first.
///   At the end of the input the open cycle is formed.
/// - frame: a pose on every frame that updates an axis.
/// No pose exists until every axis has been seen. Time is the frames' own (recorded or kernel)
/// time: nothing here reads a clock, so replay and tests are deterministic. A frame without time
/// (can::kNoTimestamp, from a capture that printed none) never times a cycle out; a pose with
/// such a sample has no time or skew (both kNoTimestamp) unless its other samples give one.

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "toolpose/can/frame.hpp"
#include "toolpose/machine/axis_decoder.hpp"

namespace toolpose::machine {

enum class PoseOn { cycle, frame };

struct AssemblerOptions {
  PoseOn pose_on = PoseOn::cycle;
  std::int64_t cycle_timeout_ns = 20'000'000;
};

struct AxisState {
  double value = 0;
  std::int64_t time_ns = 0;  ///< of the frame that carried the value
  std::uint64_t updates = 0;
  bool out_of_range = false;  ///< the last signal value was outside its DBC range
};

/// A formed pose: its sequence number and times; the values are the assembler's axis states.
struct FormedPose {
  std::uint64_t sequence;
  std::int64_t time_ns;  ///< the newest sample's time (kNoTimestamp when no sample has one)
  std::int64_t skew_ns;  ///< newest − oldest sample time (kNoTimestamp when one has no time)
  std::span<const AxisState> axes;
};

class PoseAssembler {
 public:
  PoseAssembler(std::size_t axis_count, AssemblerOptions options);

  /// The samples of one frame at time `t_ns`. Calls `on_pose(const FormedPose&)` for each pose
  /// this forms (at most two: a cycle closed by this frame, and one this frame completes).
  template <class OnPose>
  void add_frame(std::int64_t t_ns, std::span<const AxisSample> samples, OnPose&& on_pose);

  /// Frame time has moved on to `t_ns` without samples (a frame of another id, or a live clock):
  /// closes a cycle whose timeout has passed.
  template <class OnPose>
  void advance_to(std::int64_t t_ns, OnPose&& on_pose);

  /// End of input: forms the open cycle.
  template <class OnPose>
  void finish(OnPose&& on_pose);

  /// The frame time at which the open cycle times out; nullopt when no cycle is open, poses are
  /// formed per frame, or the cycle has no time.
  std::optional<std::int64_t> cycle_deadline_ns() const {
    if (options_.pose_on != PoseOn::cycle || !cycle_open_ || cycle_start_ns_ == can::kNoTimestamp) {
      return std::nullopt;
    }
    return cycle_start_ns_ + options_.cycle_timeout_ns;
  }

  std::span<const AxisState> axes() const { return axes_; }
  bool all_seen() const { return seen_count_ == axes_.size(); }
  std::uint64_t poses() const { return sequence_; }

 private:
  bool form(FormedPose& out);  // closes the open cycle; true when a pose results
  void close_cycle();
  // The cycle timeout has passed at t_ns (never for a frame or a cycle without time).
  bool timed_out(std::int64_t t_ns) const {
    return t_ns != can::kNoTimestamp && cycle_start_ns_ != can::kNoTimestamp &&
           t_ns - cycle_start_ns_ >= options_.cycle_timeout_ns;
  }

  AssemblerOptions options_;
  std::vector<AxisState> axes_;
  std::vector<unsigned char> seen_;      // flags (bytes: cheaper than vector<bool> per frame)
  std::vector<unsigned char> reported_;  // in the open cycle
  std::size_t seen_count_ = 0;
  std::size_t reported_count_ = 0;
  bool cycle_open_ = false;
  std::int64_t cycle_start_ns_ = 0;
  std::uint64_t sequence_ = 0;
};

template <class OnPose>
void PoseAssembler::add_frame(std::int64_t t_ns, std::span<const AxisSample> samples,
                              OnPose&& on_pose) {
  FormedPose p;
  if (options_.pose_on == PoseOn::cycle && cycle_open_) {
    bool repeat = timed_out(t_ns);
    for (const AxisSample& s : samples) repeat = repeat || reported_[s.axis];
    if (repeat && form(p)) on_pose(static_cast<const FormedPose&>(p));
  }
  for (const AxisSample& s : samples) {
    AxisState& a = axes_[s.axis];
    a.value = s.value;
    a.time_ns = t_ns;
    a.out_of_range = s.out_of_range;
    ++a.updates;
    if (!seen_[s.axis]) {
      seen_[s.axis] = true;
      ++seen_count_;
    }
    if (!reported_[s.axis]) {
      reported_[s.axis] = true;
      ++reported_count_;
    }
  }
  if (samples.empty()) return;
  if (!cycle_open_) {
    cycle_open_ = true;
    cycle_start_ns_ = t_ns;
  }
  if (options_.pose_on == PoseOn::frame || reported_count_ == axes_.size()) {
    if (form(p)) on_pose(static_cast<const FormedPose&>(p));
  }
}

template <class OnPose>
void PoseAssembler::advance_to(std::int64_t t_ns, OnPose&& on_pose) {
  FormedPose p;
  if (options_.pose_on == PoseOn::cycle && cycle_open_ && timed_out(t_ns) && form(p)) {
    on_pose(static_cast<const FormedPose&>(p));
  }
}

template <class OnPose>
void PoseAssembler::finish(OnPose&& on_pose) {
  FormedPose p;
  if (options_.pose_on == PoseOn::cycle && cycle_open_ && form(p)) {
    on_pose(static_cast<const FormedPose&>(p));
  }
}

}  // namespace toolpose::machine
