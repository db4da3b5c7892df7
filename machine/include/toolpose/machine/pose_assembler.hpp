#pragma once
/// When a pose is formed (docs/interface.md, "When a pose is formed"): axis samples arrive in
/// separate frames; a pose must not mix a new X with a C from an older sampling cycle.
///
/// - cycle (default): a pose is formed when every axis has reported again since the previous
///   pose; when some axes stay silent, once `cycle_timeout` of frame time has passed since the
///   first report of the open cycle (silent axes keep their last value). An axis that reports a
///   second time in an open cycle belongs to the next cycle, so the open one is formed first.
///   At the end of the input the open cycle is formed.
///   Phase lock (docs/interface.md, "Phase lock"): once some axis has reported three times, the
///   bus's period P is known (the smallest of the axes' median report intervals, refined by the
///   mean of every interval since, counted in whole periods; once locked, in the bursts counted
///   between the two reports). A bus whose recent frames' phases, taken modulo P, leave one
///   silence (the widest gap at least 3P/8 and twice every other) is bursty and locked: two
///   envelopes, the earliest burst start and the latest burst end as received, move on by P at
///   each burst, and a frame at or after the middle between them (one period on) closes the
///   open cycle like an axis reporting again. Delays never make a frame early, so that middle
///   stays inside the true silence for any delay up to half of it: poses do not depend on the
///   adapter's jitter, on frames handed over in groups, or on the order in which the drives of
///   one burst answer. A capture that starts in the middle of a burst is back in phase from its
///   third burst on. Buses spread wider are formed by the rules above alone, which delays that
///   keep the order do not change.
///   The first frames are held (docs/interface.md, "The first frames are held"): no pose is formed
///   until some axis has reported kHoldReports times and every axis three times (or kHoldNs of
///   frame time, or kHoldFrames frames, have passed); then the period comes from every interval
///   of the held frames, the lock from all of their phases, and the held frames are formed as if
///   both had been known from the start.
/// - sync: a SYNC frame (sync()) opens sampling period k; samples that follow carry values sampled
///   at that SYNC, and get its time. The pose of period k is formed when every axis has reported
///   in it, or else when SYNC k+1 arrives (counted incomplete; silent axes keep their last value;
///   a period in which no axis reported forms no pose). Until the first SYNC, poses are formed as
///   in cycle mode. The cycle timeout does not apply once SYNC is seen.
/// - frame: a pose on every frame that updates an axis.
/// No pose exists until every axis has been seen. Time is the frames' own (recorded or kernel)
/// time: nothing here reads a clock, so replay and tests are deterministic. A frame without time
/// (can::kNoTimestamp, from a capture that printed none) never times a cycle out; a pose with
/// such a sample has no time or skew (both kNoTimestamp) unless its other samples give one.

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include "toolpose/can/frame.hpp"
#include "toolpose/machine/axis_decoder.hpp"

namespace toolpose::machine {

enum class PoseOn { cycle, frame, sync };

struct AssemblerOptions {
  PoseOn pose_on = PoseOn::cycle;
  std::int64_t cycle_timeout_ns = 20'000'000;
  /// Cycle mode: hold the first frames until the bus's period and phase are known from many of
  /// them (docs/interface.md, "The first frames are held"). `toolpose replay` and `toolposed`
  /// hold; off, every pose is formed with the frame that closes it.
  bool hold_first_frames = false;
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
  /// this forms (at most two: a cycle closed by this frame, and one this frame completes; more
  /// when this frame ends the hold of the first frames).
  template <class OnPose>
  void add_frame(std::int64_t t_ns, std::span<const AxisSample> samples, OnPose&& on_pose);

  /// Frame time has moved on to `t_ns` without samples (a frame of another id, or a live clock):
  /// closes a cycle whose timeout has passed.
  template <class OnPose>
  void advance_to(std::int64_t t_ns, OnPose&& on_pose);

  /// End of input: forms the open cycle.
  template <class OnPose>
  void finish(OnPose&& on_pose);

  /// Ends the hold of the first frames, if it has not ended: forms the held frames' poses (not
  /// the open cycle). For an input that stops at an error: the poses before it come out.
  template <class OnPose>
  void end_hold(OnPose&& on_pose) {
    if (holding_) release(on_pose);
  }

  /// The frame time at which the open cycle times out; nullopt when no cycle is open, poses are
  /// formed per frame, or the cycle has no time.
  std::optional<std::int64_t> cycle_deadline_ns() const {
    if (holding_ && !held_.empty()) return held_.front().t_ns + kHoldNs;  // the hold's end
    if (options_.pose_on == PoseOn::frame || in_period() || !cycle_open_ ||
        cycle_start_ns_ == can::kNoTimestamp) {
      return std::nullopt;
    }
    return cycle_start_ns_ + options_.cycle_timeout_ns;
  }

  /// A SYNC frame at `t_ns` (sync mode; ignored otherwise): forms the open period's pose if it
  /// has not been formed, and opens the next period.
  template <class OnPose>
  void sync(std::int64_t t_ns, OnPose&& on_pose);

  std::span<const AxisState> axes() const { return axes_; }
  bool all_seen() const { return seen_count_ == axes_.size(); }
  /// Whether axis `axis` has reported at least once (held frames included).
  bool seen(std::size_t axis) const { return seen_[axis] != 0 || held_reports_[axis] != 0; }
  std::uint64_t poses() const { return sequence_; }

  /// Sync mode: SYNC frames seen, periods that ended with a pose or without one, and of those
  /// the incomplete ones (formed at the next SYNC or the end of input, or with no report at all).
  struct SyncCounts {
    std::uint64_t syncs = 0;
    std::uint64_t periods = 0;
    std::uint64_t incomplete = 0;
  };
  const SyncCounts& sync_counts() const { return sync_counts_; }
  /// The cycle period phase lock has learnt (ns), 0 while unknown.
  std::int64_t learnt_period_ns() const { return static_cast<std::int64_t>(period_ns_ + 0.5); }
  /// Whether phase lock cuts bursts (the bus is bursty and its period known).
  bool phase_locked() const { return locked_; }
  /// The next burst boundary (frame time) while phase-locked: the middle of the silence between
  /// the envelope of burst ends and that of burst starts one period on.
  std::int64_t next_cut_ns() const { return (burst_start_ns_ + burst_end_ns_ + period()) / 2; }
  /// Whether the first frames are still held (no pose formed from them yet).
  bool holding() const { return holding_; }

  /// The hold of the first frames ends once some axis has reported this often (so that the
  /// period comes from at least eight intervals) and every axis three times...
  static constexpr std::size_t kHoldReports = 9;
  /// ... or this much frame time after the first held frame (a slow bus: formed as before),
  static constexpr std::int64_t kHoldNs = 64'000'000;
  /// ... or once this many frames are held.
  static constexpr std::size_t kHoldFrames = 256;
  static constexpr std::size_t kHoldLeast = 32;

 private:
  std::int64_t period() const { return static_cast<std::int64_t>(period_ns_); }  // whole ns
  bool form(FormedPose& out);  // closes the open cycle; true when a pose results
  template <class OnPose>
  void add_now(std::int64_t t_ns, std::span<const AxisSample> samples, OnPose& on_pose);
  // Holds a frame; true when the hold is to end with it.
  bool hold(std::int64_t t_ns, std::span<const AxisSample> samples);
  // Ends the hold: the period and the lock from the held frames, then the held frames formed.
  template <class OnPose>
  void release(OnPose& on_pose);
  void learn_from_held();
  void close_cycle();
  // Cycle mode: notes the report times of a frame's samples and says whether the silence before
  // it closes the open cycle (phase lock).
  bool burst_boundary(std::int64_t t_ns, std::span<const AxisSample> samples);
  bool in_period() const {
    return options_.pose_on == PoseOn::sync && period_ns_start_ != kNoPeriod;
  }
  void end_period(bool complete) {
    ++sync_counts_.periods;
    if (!complete) ++sync_counts_.incomplete;
    period_formed_ = true;
  }
  static constexpr std::int64_t kNoPeriod = std::numeric_limits<std::int64_t>::max();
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
  // Phase lock. Per axis: the last report time and burst, the last report intervals (a ring of
  // kRing) and how many.
  static constexpr std::size_t kRing = 8;
  static constexpr std::uint64_t kNoBurst = std::numeric_limits<std::uint64_t>::max();
  struct AxisTiming {
    std::int64_t last_ns = can::kNoTimestamp;
    std::uint64_t last_burst = kNoBurst;  // the burst of the last report, while locked
    std::array<std::int64_t, kRing> intervals{};
    std::size_t interval_count = 0;
  };
  std::vector<AxisTiming> timing_;
  std::int64_t last_sample_ns_ = can::kNoTimestamp;
  double period_ns_ = 0;        // 0 while unknown
  double interval_sum_ns_ = 0;  // every interval since the bus rate was set, and in periods:
  double interval_periods_ = 0;
  // The last frame times (a ring), whose phases modulo the period show the silence.
  static constexpr std::size_t kPhaseWindow = 16;
  std::array<std::int64_t, kPhaseWindow> recent_ns_{};
  std::size_t recent_count_ = 0;
  bool locked_ = false;  // bursty and the period known: bursts are cut
  // No CAN bus repeats faster than this (a frame takes 50 µs at 1 Mbit/s): times closer than
  // that are not a bus's period, and are never locked to.
  static constexpr double kMinLockPeriodNs = 1000;
  std::size_t bursty_run_ = 0;  // frames running that showed a silence, while unlocked
  // While locked: the envelopes of burst starts and ends, taken into the open burst (the
  // earliest start and the latest end seen, moved on by the period), and the bursts counted.
  std::int64_t burst_start_ns_ = 0;
  std::int64_t burst_end_ns_ = 0;
  // Counted from 2^32, so that a report put bursts back at the lock never wraps to kNoBurst.
  std::uint64_t bursts_ = std::uint64_t{1} << 32;
  std::uint64_t cuts_ = 0;  // boundaries since the lock
  std::uint64_t intervals_since_coarse_ = 0;
  void learn_timing(std::int64_t t_ns, std::span<const AxisSample> samples);
  void count_interval(double interval_ns, double periods);  // into the mean
  double coarse_period() const;
  void recount(double coarse);  // a new bus rate: the mean again from each axis's intervals
  // The widest gap between the recent frames' phases, the next widest, and the envelopes of
  // the burst they leave.
  struct Silence {
    std::int64_t widest = 0, second = 0;
    std::int64_t start_ns = 0, end_ns = 0;
  };
  Silence silence() const;  // of the recent frames, at the period learnt
  // Of `n` frame times, relative to `ref`, at period `p`; `phase` holds n values.
  static Silence silence_of(const std::int64_t* times, std::size_t n, std::int64_t ref,
                            std::int64_t p, std::int64_t* phase);
  // The hold of the first frames (cycle mode only): the frames and their samples, the reports
  // per axis, and the phases' room (made up front: nothing allocates once poses form).
  struct HeldFrame {
    std::int64_t t_ns;
    std::size_t first, count;  // in held_samples_
  };
  bool holding_ = false;
  std::vector<HeldFrame> held_;
  std::vector<AxisSample> held_samples_;
  std::vector<std::size_t> held_reports_;
  std::vector<std::int64_t> held_scratch_;
  std::vector<std::int64_t> held_bins_;     // per axis: the burst of its last held report
  static constexpr std::size_t kSteps = 5;  // bursts from one report to the next: 0 to 4 or more
  std::vector<std::size_t> held_steps_;     // per axis, how many of each
  // Set when the held frames did not show a bursty bus: the quick lock of a capture's first
  // frames does not apply, the silence must show in 16 frames running.
  bool settled_ = false;
  bool bursty(const Silence& s) const;
  Silence fold_held(double p);  // the held frames' silence at period p
  // At the end of the hold: the period near `p0` (the mean) at which the held frames' phases
  // are cut as the bus's bursts (docs/interface.md, "The first frames are held"), and their
  // silence in `out`.
  double held_period(double p0, Silence& out);
  double held_reach(double p0) const;  // how far off the mean can be
  // The axes' steps from one burst to the next, the held frames cut at period p, that are not
  // each axis's usual step.
  std::size_t irregular_steps(double p, const Silence& s);
  // Sync mode: the open period's SYNC time (kNoPeriod before the first SYNC), and whether its
  // pose has been formed.
  std::int64_t period_ns_start_ = kNoPeriod;
  bool period_formed_ = true;
  SyncCounts sync_counts_;
};

template <class OnPose>
void PoseAssembler::add_frame(std::int64_t t_ns, std::span<const AxisSample> samples,
                              OnPose&& on_pose) {
  if (holding_) {
    if (t_ns != can::kNoTimestamp && !samples.empty()) {
      if (hold(t_ns, samples)) release(on_pose);
      return;
    }
    release(on_pose);  // a frame without time (or samples) is never held: nor is what came before
  }
  add_now(t_ns, samples, on_pose);
}

template <class OnPose>
void PoseAssembler::release(OnPose& on_pose) {
  holding_ = false;
  learn_from_held();
  for (const HeldFrame& f : held_) {
    add_now(f.t_ns, std::span<const AxisSample>(held_samples_.data() + f.first, f.count), on_pose);
  }
  held_.clear();
  held_samples_.clear();
}

template <class OnPose>
void PoseAssembler::add_now(std::int64_t t_ns, std::span<const AxisSample> samples,
                            OnPose& on_pose) {
  FormedPose p;
  const bool period = in_period();
  if (period) {
    t_ns = period_ns_start_;  // sampled at the SYNC
  } else if (options_.pose_on != PoseOn::frame) {
    const bool boundary = burst_boundary(t_ns, samples);
    if (cycle_open_) {
      bool repeat = boundary || timed_out(t_ns);
      for (const AxisSample& s : samples) repeat = repeat || reported_[s.axis];
      if (repeat && form(p)) on_pose(static_cast<const FormedPose&>(p));
    }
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
  if (period) {
    // A value after the period's pose (a second PDO of one axis) only updates the state.
    if (!period_formed_ && reported_count_ == axes_.size()) {
      std::fill(reported_.begin(), reported_.end(), 0);
      reported_count_ = 0;
      if (all_seen()) {
        end_period(true);
        if (form(p)) on_pose(static_cast<const FormedPose&>(p));
      }
    }
    return;
  }
  if (!cycle_open_) {
    cycle_open_ = true;
    cycle_start_ns_ = t_ns;
  }
  if (options_.pose_on == PoseOn::frame || reported_count_ == axes_.size()) {
    if (form(p)) on_pose(static_cast<const FormedPose&>(p));
  }
}

template <class OnPose>
void PoseAssembler::sync(std::int64_t t_ns, OnPose&& on_pose) {
  if (options_.pose_on != PoseOn::sync) return;
  if (holding_) release(on_pose);
  ++sync_counts_.syncs;
  FormedPose p;
  if (period_ns_start_ != kNoPeriod && !period_formed_) {
    const bool any = reported_count_ > 0;
    end_period(false);
    if (any && form(p)) on_pose(static_cast<const FormedPose&>(p));
  } else if (period_ns_start_ == kNoPeriod && cycle_open_ && form(p)) {
    on_pose(static_cast<const FormedPose&>(p));  // the cycle before the first SYNC
  }
  close_cycle();
  period_ns_start_ = t_ns;
  period_formed_ = false;
}

template <class OnPose>
void PoseAssembler::advance_to(std::int64_t t_ns, OnPose&& on_pose) {
  if (holding_ && !held_.empty() && t_ns != can::kNoTimestamp &&
      t_ns - held_.front().t_ns >= kHoldNs) {
    release(on_pose);
  }
  FormedPose p;
  if (options_.pose_on != PoseOn::frame && !in_period() && cycle_open_ && timed_out(t_ns) &&
      form(p)) {
    on_pose(static_cast<const FormedPose&>(p));
  }
}

template <class OnPose>
void PoseAssembler::finish(OnPose&& on_pose) {
  if (holding_) release(on_pose);
  FormedPose p;
  if (in_period()) {
    if (!period_formed_) {
      const bool any = reported_count_ > 0;
      end_period(false);
      if (any && form(p)) on_pose(static_cast<const FormedPose&>(p));
    }
    return;
  }
  if (options_.pose_on != PoseOn::frame && cycle_open_ && form(p)) {
    on_pose(static_cast<const FormedPose&>(p));
  }
}

}  // namespace toolpose::machine
