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
      timing_(axis_count) {}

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
  // Phases of the recent frames relative to the newest, in [0, P): the widest gap between two
  // neighbours (around the circle) is the silence between bursts.
  const std::int64_t p = period();
  const std::size_t n = std::min(recent_count_, kPhaseWindow);
  const std::int64_t ref = recent_ns_[(recent_count_ - 1) % kPhaseWindow];
  std::array<std::int64_t, kPhaseWindow> phase{};
  for (std::size_t k = 0; k < n; ++k) {
    std::int64_t d = (recent_ns_[k] - ref) % p;
    phase[k] = d < 0 ? d + p : d;
  }
  std::sort(phase.begin(), phase.begin() + static_cast<std::ptrdiff_t>(n));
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
  // taken into the burst that holds the newest frame.
  out.start_ns = ref + (g == 0 ? 0 : phase[g] - p);
  out.end_ns = ref + phase[g == 0 ? n - 1 : g - 1];
  return out;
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
    // The coarse period: the smallest median interval of an axis with two (a drive that reports
    // at a multiple of the others' rate sets it).
    double coarse = 0;
    for (const AxisTiming& a : timing_) {
      if (a.interval_count < 2) continue;
      const auto m = static_cast<double>(median(a.intervals, a.interval_count));
      if (coarse == 0 || m < coarse) coarse = m;
    }
    // A median a third away from the period in use (while locked: half above or a third
    // below, since a drive's last eight intervals may stray that far near the bound) is a new
    // bus rate: the mean starts again, and so does the lock. Otherwise the mean is the period,
    // and the measure by which later intervals are counted.
    const bool new_rate = locked_ ? coarse > 1.5 * period_ns_ || 1.5 * coarse < period_ns_
                                  : std::abs(coarse - period_ns_) > period_ns_ / 3;
    if (coarse > 0 && (period_ns_ == 0 || new_rate)) {
      // Counted again from the intervals each axis still holds.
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
    if (bursty_run_ == 0 || (recent_count_ > 4 * timing_.size() && bursty_run_ < kPhaseWindow)) {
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
