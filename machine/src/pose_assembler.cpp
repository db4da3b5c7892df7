#include "toolpose/machine/pose_assembler.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace toolpose::machine {

PoseAssembler::PoseAssembler(std::size_t axis_count, AssemblerOptions options)
    : options_(options),
      axes_(axis_count),
      seen_(axis_count, 0),
      reported_(axis_count, 0),
      timing_(axis_count),
      holding_(options.pose_on == PoseOn::cycle && options.hold_first_frames),
      held_reports_(axis_count, 0) {
  if (holding_) {
    held_.reserve(kHoldFrames);
    held_samples_.reserve(kHoldFrames * kMaxSamplesPerFrame);
    held_scratch_.resize(kHoldFrames);
    held_bins_.resize(axis_count);
    held_steps_.resize(axis_count * kSteps);
  }
}

namespace {

template <std::size_t N>
std::int64_t median(std::array<std::int64_t, N> values, std::size_t count) {
  const std::size_t n = std::min(count, N);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   values.begin() + static_cast<std::ptrdiff_t>(n));
  return values[n / 2];
}

}  // namespace

PoseAssembler::Silence PoseAssembler::silence() const {
  // Phases of the recent frames relative to the newest.
  std::array<std::int64_t, kPhaseWindow> phase{};
  return silence_of(recent_ns_.data(), std::min(recent_count_, kPhaseWindow),
                    recent_ns_[(recent_count_ - 1) % kPhaseWindow], period(), phase.data());
}

PoseAssembler::Silence PoseAssembler::silence_of(const std::int64_t* times, std::size_t n,
                                                 std::int64_t ref, std::int64_t p,
                                                 std::int64_t* phase) {
  // Phases relative to `ref`, in [0, P): the widest gap between two neighbours (around the
  // circle) is the silence between bursts.
  for (std::size_t k = 0; k < n; ++k) {
    std::int64_t d = (times[k] - ref) % p;
    phase[k] = d < 0 ? d + p : d;
  }
  std::sort(phase, phase + n);
  // The gap before phase[g]: g = 0 is the one around the circle, from phase[n − 1] to P.
  Silence out;
  std::size_t g = 0;
  out.widest = phase[0] + p - phase[n - 1];
  for (std::size_t k = 1; k < n; ++k) {
    const std::int64_t gap = phase[k] - phase[k - 1];
    if (gap > out.widest) {
      out.second = out.widest;
      out.widest = gap;
      g = k;
    } else {
      out.second = std::max(out.second, gap);
    }
  }
  // The frames after it in phase order up to the frames before it are one burst as received:
  // its first phase is the envelope of burst starts, its last the envelope of burst ends, both
  // taken into the burst that holds the frame at `ref`.
  out.start_ns = ref + (g == 0 ? 0 : phase[g] - p);
  out.end_ns = ref + phase[g == 0 ? n - 1 : g - 1];
  return out;
}

bool PoseAssembler::hold(std::int64_t t_ns, std::span<const AxisSample> samples) {
  held_.push_back({t_ns, held_samples_.size(), samples.size()});
  held_samples_.insert(held_samples_.end(), samples.begin(), samples.end());
  std::size_t most = 0;
  bool every = true;
  for (const AxisSample& s : samples) ++held_reports_[static_cast<std::size_t>(s.axis)];
  for (std::size_t r : held_reports_) {
    most = std::max(most, r);
    every = every && r >= 3;
  }
  return (most >= kHoldReports && every && held_.size() >= kHoldLeast) ||
         t_ns - held_.front().t_ns >= kHoldNs || held_.size() == kHoldFrames ||
         held_samples_.size() + kMaxSamplesPerFrame > held_samples_.capacity();
}

void PoseAssembler::learn_from_held() {
  std::fill(held_reports_.begin(), held_reports_.end(), 0);
  if (held_.empty()) return;
  // The period from every interval of the held frames (the medians, then the mean counted in
  // whole periods): delays cancel in the sum. Then the per-axis state starts again, the period
  // kept with the weight of the periods it was counted from, and the held frames are formed
  // with it.
  for (const HeldFrame& f : held_) {
    learn_timing(f.t_ns, std::span<const AxisSample>(held_samples_.data() + f.first, f.count));
  }
  // The medians of all the held intervals, not of the first two or three, count them.
  if (const double coarse = coarse_period(); coarse > 0) {
    recount(coarse);
    if (interval_periods_ > 0) period_ns_ = interval_sum_ns_ / interval_periods_;
  }
  const double weight = interval_periods_;
  std::fill(timing_.begin(), timing_.end(), AxisTiming{});
  intervals_since_coarse_ = 0;
  if (period_ns_ < kMinLockPeriodNs || held_.size() < 2 * timing_.size()) return;
  // The lock from the phases of every held frame, at the burst of the first.
  Silence s;
  period_ns_ = held_period(period_ns_, s);
  interval_sum_ns_ = period_ns_ * weight;
  if (8 * s.widest >= 3 * period() && s.widest >= 2 * s.second) {
    locked_ = true;
    burst_start_ns_ = s.start_ns;
    burst_end_ns_ = s.end_ns;
    cuts_ = 28;  // the period is known from many bursts: the envelopes widen by P/32 from now on
  } else {
    settled_ = true;  // not bursty in many bursts: no quick lock on the first few frames
  }
}

PoseAssembler::Silence PoseAssembler::fold_held(double p) {
  const std::size_t n = held_.size();
  for (std::size_t k = 0; k < n; ++k) held_scratch_[k] = held_[k].t_ns;
  return silence_of(held_scratch_.data(), n, held_.front().t_ns, static_cast<std::int64_t>(p),
                    held_scratch_.data());
}

std::size_t PoseAssembler::irregular_steps(double p, const Silence& s) {
  // The held frames cut into bursts in the middle of the widest gap at period p; for each axis,
  // the steps from one report's burst to the next one's that are not its usual step.
  const auto whole = static_cast<std::int64_t>(p);
  const std::int64_t cut = s.start_ns - s.widest / 2;
  std::fill(held_bins_.begin(), held_bins_.end(), -1);
  std::fill(held_steps_.begin(), held_steps_.end(), 0);
  for (const HeldFrame& f : held_) {
    const std::int64_t bin = (f.t_ns - cut) / whole;
    for (std::size_t k = 0; k < f.count; ++k) {
      const auto axis = static_cast<std::size_t>(held_samples_[f.first + k].axis);
      auto& last = held_bins_[axis];
      if (last >= 0) ++held_steps_[axis * kSteps + std::min<std::size_t>(bin - last, kSteps - 1)];
      last = bin;
    }
  }
  std::size_t count = 0;
  for (std::size_t axis = 0; axis < held_bins_.size(); ++axis) {
    const auto* h = held_steps_.data() + axis * kSteps;
    std::size_t all = 0, usual = 0;
    for (std::size_t k = 0; k < kSteps; ++k) {
      all += h[k];
      usual = std::max(usual, h[k]);
    }
    count += all - usual;
  }
  return count;
}

double PoseAssembler::held_reach(double p0) const {
  // Each axis's reports lie within its delays (and its place in the burst) of one line, so the
  // spread of its residuals over the periods it spans bounds its own mean's error; an interval
  // counted wrong leaves residuals of half a period. The widest of the axes'.
  double reach = 0;
  for (std::size_t axis = 0; axis < timing_.size(); ++axis) {
    std::int64_t from = can::kNoTimestamp, to = 0;
    double low = 0, high = 0;
    for (const HeldFrame& f : held_) {
      bool has = false;
      for (std::size_t k = 0; k < f.count; ++k)
        has = has || static_cast<std::size_t>(held_samples_[f.first + k].axis) == axis;
      if (!has) continue;
      if (from == can::kNoTimestamp) from = f.t_ns;
      to = f.t_ns;
      const auto d = static_cast<double>(f.t_ns - from);
      const double r = d - std::round(d / p0) * p0;
      low = std::min(low, r);
      high = std::max(high, r);
    }
    if (from == can::kNoTimestamp) continue;  // an axis not heard in the hold
    const double spanned = std::round(static_cast<double>(to - from) / p0);
    if (spanned < 1) continue;
    reach = std::max(reach, 2 * (high - low) >= p0 ? p0 : (high - low) / spanned);
  }
  return reach;
}

double PoseAssembler::held_period(double p0, Silence& out) {
  // Near the bound the mean can be off by a tenth (an interval of 1.5 P is one period or two).
  // Of the periods within the mean's reach of it (at most P/4), tried in steps that move the
  // last held frame's phase by P/512: those that leave the fewest irregular steps (a wrong
  // period carries frames over the cut as the held span goes on), in the longest run of them
  // next to each other, and of that run the one that leaves the widest silence — a delay only
  // ever narrows the silence, and so does a period that is off. Whether the bus is bursty is
  // judged by that silence (at the bound it is 3P/8).
  const double span = static_cast<double>(held_.back().t_ns - held_.front().t_ns);
  const double range = std::min(p0 / 4, held_reach(p0));
  const double step = span > 0 ? std::max({1.0, p0 * p0 / (512 * span), range / 2048}) : p0;
  const auto steps = static_cast<int>(range / step);
  std::size_t best = std::numeric_limits<std::size_t>::max();
  double lo = p0, hi = p0, run_lo = p0;  // the longest run, and where the current one began
  bool in_run = false;
  Silence run_widest;  // the widest silence of the current run, and its period
  double run_widest_p = p0, widest_p = p0;
  for (int k = -steps; k <= steps; ++k) {
    const double p = p0 + k * step;
    const Silence s = fold_held(p);
    const std::size_t r = irregular_steps(p, s);
    if (r < best || (r == best && !in_run)) {
      if (r < best) lo = hi = p;
      best = r;
      run_lo = p;
      run_widest = s;
      run_widest_p = p;
      in_run = true;
    } else if (r > best) {
      in_run = false;
      continue;
    } else if (s.widest > run_widest.widest) {
      run_widest = s;
      run_widest_p = p;
    }
    if (p - run_lo >= hi - lo) {
      lo = run_lo;
      hi = p;
      out = run_widest;
      widest_p = run_widest_p;
    }
  }
  return widest_p;
}

bool PoseAssembler::bursty(const Silence& s) const {
  // A bursty bus leaves a silence of at least 3P/8 between bursts as received (a burst spread
  // over at most P/4, frames delayed by at most half the rest); a bus spread evenly over the
  // period leaves several gaps of about the same width, none of them the silence.
  return recent_count_ >= 2 * timing_.size() && 8 * s.widest >= 3 * period() &&
         s.widest >= 2 * s.second;
}

void PoseAssembler::count_interval(double interval_ns, double periods) {
  // Delays cancel in the sum, so the mean of every interval, counted in the whole periods it
  // spans (a skipped report spans two), is the exact period.
  if (periods >= 1) {
    interval_sum_ns_ += interval_ns;
    interval_periods_ += periods;
  }
}

double PoseAssembler::coarse_period() const {
  // The smallest median interval of an axis with two (a drive that reports at a multiple of the
  // others' rate sets it); 0 while there is none.
  double coarse = 0;
  for (const AxisTiming& a : timing_) {
    if (a.interval_count < 2) continue;
    const auto m = static_cast<double>(median(a.intervals, a.interval_count));
    if (coarse == 0 || m < coarse) coarse = m;
  }
  return coarse;
}

void PoseAssembler::recount(double coarse) {
  // Counted again from the intervals each axis still holds, each in whole periods of `coarse`.
  interval_sum_ns_ = 0;
  interval_periods_ = 0;
  for (AxisTiming& a : timing_) {
    for (std::size_t k = 0; k < std::min(a.interval_count, kRing); ++k) {
      const auto interval = static_cast<double>(a.intervals[k]);
      count_interval(interval, std::round(interval / coarse));
    }
    a.last_burst = kNoBurst;
  }
  period_ns_ = coarse;
  locked_ = false;
}

void PoseAssembler::learn_timing(std::int64_t t_ns, std::span<const AxisSample> samples) {
  bool new_interval = false;
  for (const AxisSample& s : samples) {
    AxisTiming& a = timing_[static_cast<std::size_t>(s.axis)];
    if (a.last_ns != can::kNoTimestamp && t_ns > a.last_ns) {
      const std::int64_t interval = t_ns - a.last_ns;
      a.intervals[a.interval_count++ % kRing] = interval;
      new_interval = true;
      // While locked the bursts between two reports are counted, not guessed from the
      // interval: a delay near the bound makes an interval look like none or two periods.
      if (locked_ && a.last_burst != kNoBurst) {
        count_interval(static_cast<double>(interval), static_cast<double>(bursts_ - a.last_burst));
      } else if (period_ns_ > 0) {
        count_interval(static_cast<double>(interval),
                       std::round(static_cast<double>(interval) / period_ns_));
      }
    }
    a.last_ns = t_ns;
    a.last_burst = locked_ ? bursts_ : kNoBurst;
  }
  // The coarse period from the medians: while it is being learnt, then every 16th interval.
  if (new_interval && (!locked_ || ++intervals_since_coarse_ % 16 == 0)) {
    const double coarse = coarse_period();
    // A median a third away from the period in use (while locked: half above or a third
    // below, since a drive's last eight intervals may stray that far near the bound) is a new
    // bus rate: the mean starts again, and so does the lock. Otherwise the mean is the period,
    // and the measure by which later intervals are counted.
    const bool new_rate = locked_ ? coarse > 1.5 * period_ns_ || 1.5 * coarse < period_ns_
                                  : std::abs(coarse - period_ns_) > period_ns_ / 3;
    if (coarse > 0 && (period_ns_ == 0 || new_rate)) recount(coarse);
  }
  if (new_interval && interval_periods_ > 0) period_ns_ = interval_sum_ns_ / interval_periods_;
}

bool PoseAssembler::burst_boundary(std::int64_t t_ns, std::span<const AxisSample> samples) {
  if (samples.empty() || t_ns == can::kNoTimestamp) return false;
  recent_ns_[recent_count_++ % kPhaseWindow] = t_ns;
  const std::int64_t previous = last_sample_ns_;
  last_sample_ns_ = t_ns;
  bool boundary = false;
  if (locked_ && period_ns_ < kMinLockPeriodNs) locked_ = false;  // the period fell (a new rate)
  if (locked_) {
    // The boundary after the open burst is the middle of the silence between the envelope of
    // burst ends and that of burst starts one period on. Delays never make a frame early, so
    // for any delay up to half the silence every frame of the burst comes before it and every
    // frame of the next one after it (docs/interface.md, "Phase lock").
    const std::int64_t p = period();
    const std::int64_t cut = next_cut_ns();
    if (t_ns >= cut) {
      // A new burst (or, after a pause, the first after several periods): the envelopes move
      // on by the periods passed, a little less tight each time so that they follow a period
      // that is not yet exact, and take this frame.
      const std::int64_t periods = (t_ns - cut) / p + 1;
      const auto widen = static_cast<std::int64_t>(std::min<std::uint64_t>(32, 4 + cuts_));
      const std::int64_t leak = periods * (p / widen);
      burst_start_ns_ = std::min(burst_start_ns_ + periods * p + leak, t_ns);
      burst_end_ns_ = std::max(burst_end_ns_ + periods * p - leak, t_ns);
      bursts_ += static_cast<std::uint64_t>(periods);
      boundary = true;
    } else {
      burst_end_ns_ = std::max(burst_end_ns_, t_ns);
    }
  }
  learn_timing(t_ns, samples);
  if (period_ns_ < kMinLockPeriodNs || previous == can::kNoTimestamp) return boundary;
  if (!locked_) {
    // Locked once the period is known and the bus shows itself bursty. The envelopes come
    // from the recent frames' phases.
    const Silence found = silence();
    // In a capture's first bursts at once, so that a capture that starts mid-burst is back in
    // phase by its third; later (a bus that did not look bursty, or was unlocked) only once the
    // silence has shown in 16 frames running, so that a rare wide gap on an evenly spread bus
    // with jitter does not lock it.
    bursty_run_ = bursty(found) ? bursty_run_ + 1 : 0;
    if (bursty_run_ == 0 ||
        ((settled_ || recent_count_ > 4 * timing_.size()) && bursty_run_ < kPhaseWindow)) {
      return boundary;
    }
    locked_ = true;
    // The period measured so far came from intervals guessed whole by rounding; from now on the
    // bursts between two reports count them. It keeps the weight of one period.
    if (interval_periods_ > 1) {
      interval_sum_ns_ = period_ns_;
      interval_periods_ = 1;
    }
    burst_start_ns_ = found.start_ns;
    burst_end_ns_ = found.end_ns;
    cuts_ = 0;
    // The middle of the silence in front of the open burst: the frame before this one lies
    // before it when this one starts the burst. Each axis's last report is put in its burst:
    // before that middle, one more burst back per period.
    const std::int64_t p = period();
    const std::int64_t before = (burst_start_ns_ + burst_end_ns_ - p) / 2;
    if (previous < before) {
      ++bursts_;
      boundary = true;
    }
    for (AxisTiming& a : timing_) {
      if (a.last_ns == can::kNoTimestamp) continue;
      const std::int64_t back = a.last_ns >= before ? 0 : (before - a.last_ns) / p + 1;
      a.last_burst = bursts_ - static_cast<std::uint64_t>(back);
    }
    return boundary;
  }
  // The spread is measured again every 64th burst: a bus that is no longer bursty is formed by
  // the other rules.
  if (boundary && ++cuts_ % 64 == 0) {
    // With some slack below the lock's own thresholds: a bursty bus near the bound leaves a
    // silence close to them.
    const Silence s = silence();
    if (4 * s.widest < period() || 2 * s.widest < 3 * s.second) locked_ = false;
  }
  return boundary;
}

void PoseAssembler::close_cycle() {
  std::fill(reported_.begin(), reported_.end(), 0);
  reported_count_ = 0;
  cycle_open_ = false;
}

bool PoseAssembler::form(FormedPose& out) {
  close_cycle();
  if (!all_seen()) return false;            // no pose until every axis has been seen
  std::int64_t newest = can::kNoTimestamp;  // the smallest value: max() ignores it
  std::int64_t oldest = std::numeric_limits<std::int64_t>::max();
  bool untimed = false;
  for (const AxisState& a : axes_) {
    untimed = untimed || a.time_ns == can::kNoTimestamp;
    newest = std::max(newest, a.time_ns);
    oldest = std::min(oldest, a.time_ns);
  }
  out = {++sequence_, newest, untimed ? can::kNoTimestamp : newest - oldest, axes_};
  return true;
}

}  // namespace toolpose::machine
