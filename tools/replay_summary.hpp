#pragma once
/// `toolpose replay --format summary` (docs/interface.md, "replay"), and what it counts: the
/// chosen channels' pipelines, what each frame was for them together, the recording's span.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "toolpose/can/candump_file.hpp"
#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/pose_pipeline.hpp"

namespace toolpose::tools {

// The times of the frames that have one: the first and the last.
struct TimeSpan {
  bool have = false;
  std::int64_t first = 0, last = 0;
  void add(std::int64_t t) {
    if (t == can::kNoTimestamp) return;
    if (!have) first = t;
    have = true;
    last = t;
  }
};

// One channel's poses (every pose of a machine without channels).
struct ChannelRun {
  machine::MachineSetup setup;
  machine::PosePipeline pipeline;
};

// What each frame was for the chosen channels together: decoded when a channel used it, a
// decode error when one could not, else unmapped (each channel's own pipeline sees the other
// channels' frames as unmapped). With one channel, its pipeline's counts.
class FrameTally {
 public:
  void before(const std::vector<std::unique_ptr<ChannelRun>>& runs) {
    decoded_ = errors_ = 0;
    for (const auto& r : runs) {
      decoded_ += r->pipeline.counters().decoded;
      errors_ += r->pipeline.counters().decode_errors;
    }
  }
  void after(const std::vector<std::unique_ptr<ChannelRun>>& runs) {
    std::uint64_t decoded = 0, errors = 0;
    for (const auto& r : runs) {
      decoded += r->pipeline.counters().decoded;
      errors += r->pipeline.counters().decode_errors;
    }
    ++(decoded > decoded_ ? counts.decoded
       : errors > errors_ ? counts.decode_errors
                          : counts.unmapped);
  }
  machine::FrameCounters counts;

 private:
  std::uint64_t decoded_ = 0, errors_ = 0;
};

/// `--format summary`: the counts, the span and the last pose. `tally` counts the frames;
/// `channels` are the chosen channels' pipelines, whose poses are counted (per channel on a
/// machine with channels) and whose latest pose is the last one.
void append_summary(std::string& s, const can::LineCounts& lc, const FrameTally& tally,
                    const std::vector<machine::PosePipeline*>& channels, const TimeSpan& span);

}  // namespace toolpose::tools
