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

bool PoseAssembler::bursty() const {
  // The axes' median offsets from the reference axis (axis 0's last report, or the first axis
  // that has reported): a bursty bus keeps them within a small part of the period, whatever
  // order its drives answer in; a bus spread evenly over the period has them far apart.
  // Each axis's offset is the circular mean of its last ones (an offset near ±P/2 is one place
  // on the circle, not two).
  double lo = 0, hi = 0;
  const double to_angle = 2 * 3.141592653589793 / period_ns_;
  for (const AxisTiming& a : timing_) {
    const std::size_t n = std::min(a.offset_count, kRing);
    if (a.last_ns == can::kNoTimestamp) continue;  // not heard yet
    if (n < 2) return false;                       // an axis heard once: too soon to tell
    double sx = 0, sy = 0;
    for (std::size_t k = 0; k < n; ++k) {
      sx += std::cos(static_cast<double>(a.offsets[k]) * to_angle);
      sy += std::sin(static_cast<double>(a.offsets[k]) * to_angle);
    }
    const double m = std::atan2(sy, sx) / to_angle;
    lo = std::min(lo, m);
    hi = std::max(hi, m);
  }
  return hi - lo <= 3 * period_ns_ / 8;
}

void PoseAssembler::place_next_cut(std::int64_t after_ns) {
  // Phases of the recent frames relative to the newest, in [0, P): the widest gap between two
  // neighbours (around the circle) is the silence between bursts; the boundary is its middle.
  const auto p = static_cast<std::int64_t>(period_ns_);
  const std::size_t n = std::min(recent_count_, kPhaseWindow);
  const std::int64_t ref = recent_ns_[(recent_count_ - 1) % kPhaseWindow];
  std::array<std::int64_t, kPhaseWindow> phase{};
  for (std::size_t k = 0; k < n; ++k) {
    std::int64_t d = (recent_ns_[k] - ref) % p;
    phase[k] = d < 0 ? d + p : d;
  }
  std::sort(phase.begin(), phase.begin() + static_cast<std::ptrdiff_t>(n));
  std::int64_t best_gap = phase[0] + p - phase[n - 1], middle = phase[n - 1] + best_gap / 2;
  for (std::size_t k = 1; k < n; ++k) {
    const std::int64_t gap = phase[k] - phase[k - 1];
    if (gap > best_gap) {
      best_gap = gap;
      middle = phase[k - 1] + gap / 2;
    }
  }
  // The first ref + middle + j·P after `after_ns`.
  std::int64_t cut = ref + middle % p;
  if (cut <= after_ns) {
    cut += ((after_ns - cut) / p + 1) * p;
  } else {
    cut -= ((cut - after_ns - 1) / p) * p;
  }
  next_cut_ns_ = cut;
}

void PoseAssembler::count_interval(double interval_ns, double period_ns) {
  // Counted as the whole number of periods it spans (a skipped report spans two): delays cancel
  // in the sum, so the mean of every interval is the exact period.
  const double periods = std::round(interval_ns / period_ns);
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
      if (period_ns_ > 0) count_interval(static_cast<double>(interval), period_ns_);
    }
    a.last_ns = t_ns;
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
    // A median a third away from the period in use is a new bus rate: the mean starts again.
    // Otherwise the mean is the period, and the measure by which later intervals are counted.
    if (coarse > 0 && (period_ns_ == 0 || std::abs(coarse - period_ns_) > period_ns_ / 3)) {
      // Counted again from the intervals each axis still holds.
      interval_sum_ns_ = 0;
      interval_periods_ = 0;
      for (const AxisTiming& a : timing_) {
        for (std::size_t k = 0; k < std::min(a.interval_count, kRing); ++k)
          count_interval(static_cast<double>(a.intervals[k]), coarse);
      }
      period_ns_ = coarse;
    }
  }
  if (new_interval && interval_periods_ > 0) period_ns_ = interval_sum_ns_ / interval_periods_;
  // Offsets from the reference axis's last report (the first axis heard), for the spread:
  // reduced modulo the period when the spread is measured.
  if (reference_axis_ < 0) reference_axis_ = samples.front().axis;
  const std::int64_t ref_ns = timing_[static_cast<std::size_t>(reference_axis_)].last_ns;
  for (const AxisSample& s : samples) {
    AxisTiming& a = timing_[static_cast<std::size_t>(s.axis)];
    a.offsets[a.offset_count++ % kRing] = t_ns - ref_ns;
  }
}

bool PoseAssembler::burst_boundary(std::int64_t t_ns, std::span<const AxisSample> samples) {
  if (samples.empty() || t_ns == can::kNoTimestamp) return false;
  learn_timing(t_ns, samples);
  recent_ns_[recent_count_++ % kPhaseWindow] = t_ns;
  const std::int64_t previous = last_sample_ns_;
  last_sample_ns_ = t_ns;
  if (period_ns_ <= 0 || previous == can::kNoTimestamp) return false;
  if (!locked_) {
    // Locked once the period is known and the bus shows itself bursty: cuts from the next
    // boundary after the frame before this one.
    if (!bursty()) return false;
    locked_ = true;
    place_next_cut(previous);
  }
  if (t_ns < next_cut_ns_) return false;
  // A boundary lies between the frame before and this one: a new burst. The next boundary is
  // placed from the phases seen so far, this frame's included; every 8th burst the spread is
  // measured again (a bus that is no longer bursty is formed by the other rules).
  // The spread is measured again every 64th burst, the phase at every burst of the first 32,
  // then at every 8th (the period is exact by then: in between, the boundary moves on by it).
  ++cuts_;
  if (cuts_ % 64 == 0 && !bursty()) {
    locked_ = false;
    return true;
  }
  if (cuts_ < 32 || cuts_ % 8 == 0) {
    place_next_cut(t_ns);
  } else {
    const auto p = static_cast<std::int64_t>(period_ns_);
    next_cut_ns_ += ((t_ns - next_cut_ns_) / p + 1) * p;
  }
  return true;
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
