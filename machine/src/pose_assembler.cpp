#include "toolpose/machine/pose_assembler.hpp"

#include <algorithm>
#include <limits>

namespace toolpose::machine {

PoseAssembler::PoseAssembler(std::size_t axis_count, AssemblerOptions options)
    : options_(options),
      axes_(axis_count),
      seen_(axis_count, 0),
      reported_(axis_count, 0),
      last_report_ns_(axis_count, can::kNoTimestamp) {}

bool PoseAssembler::burst_boundary(std::int64_t t_ns, std::span<const AxisSample> samples) {
  if (samples.empty() || t_ns == can::kNoTimestamp) return false;
  // A silence of more than half the period since the last axis frame: the bus is between bursts.
  const bool boundary = period_ns_ > 0 && last_sample_ns_ != can::kNoTimestamp &&
                        t_ns - last_sample_ns_ > period_ns_ / 2;
  last_sample_ns_ = t_ns;
  bool learnt = false;
  for (const AxisSample& s : samples) {
    std::int64_t& last = last_report_ns_[static_cast<std::size_t>(s.axis)];
    if (last != can::kNoTimestamp && t_ns > last) {
      intervals_[interval_count_ % intervals_.size()] = t_ns - last;
      ++interval_count_;
      learnt = true;
    }
    last = t_ns;
  }
  if (learnt) {
    // The median of the last intervals: one late or doubled frame does not move it.
    std::array<std::int64_t, 8> sorted = intervals_;
    const std::size_t n = std::min(interval_count_, sorted.size());
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(n / 2),
                     sorted.begin() + static_cast<std::ptrdiff_t>(n));
    period_ns_ = sorted[n / 2];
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
