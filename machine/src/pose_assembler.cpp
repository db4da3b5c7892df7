#include "toolpose/machine/pose_assembler.hpp"

#include <algorithm>
#include <limits>

namespace toolpose::machine {

PoseAssembler::PoseAssembler(std::size_t axis_count, AssemblerOptions options)
    : options_(options), axes_(axis_count), seen_(axis_count, 0), reported_(axis_count, 0) {}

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
