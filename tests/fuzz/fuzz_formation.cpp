// libFuzzer: pose formation (docs/interface.md, "When a pose is formed", "Phase lock") over any
// sequence of frames: times that jump, stand still or go back, any axis, in every mode. Never
// a crash, a division by zero or an overflow the sanitizers see; and what must hold whatever the
// timing: sequence numbers run 1, 2, 3, ...; a frame forms at most two poses (the one that ends
// the hold of the first frames, when they are held, at most two per held frame); no pose before
// every axis has been seen; a pose's time is its newest sample's and its skew newest − oldest.
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "toolpose/machine/pose_assembler.hpp"

namespace {

using namespace toolpose::machine;

struct Reader {
  const std::uint8_t* p;
  std::size_t n;
  template <class T>
  T take() {
    T v{};
    const std::size_t k = std::min(sizeof v, n);
    std::memcpy(&v, p, k);
    p += k;
    n -= k;
    return v;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in{data, size};
  const auto head = in.take<std::uint8_t>();
  const std::size_t axes = 1 + head % 5;
  AssemblerOptions options;
  options.pose_on = head / 5 % 3 == 0   ? PoseOn::cycle
                    : head / 5 % 3 == 1 ? PoseOn::frame
                                        : PoseOn::sync;
  options.hold_first_frames = head / 15 % 2 == 1;
  options.cycle_timeout_ns = 1 + in.take<std::uint16_t>() * std::int64_t{1000};
  PoseAssembler a(axes, options);
  std::uint64_t expected = 1;
  std::size_t formed = 0;
  auto on_pose = [&](const FormedPose& p) {
    if (p.sequence != expected++ || !a.all_seen() || p.axes.size() != axes) std::abort();
    std::int64_t newest = std::numeric_limits<std::int64_t>::min();
    std::int64_t oldest = std::numeric_limits<std::int64_t>::max();
    bool untimed = false;
    for (const AxisState& s : p.axes) {
      untimed = untimed || s.time_ns == toolpose::can::kNoTimestamp;
      newest = std::max(newest, s.time_ns);
      oldest = std::min(oldest, s.time_ns);
    }
    if (p.time_ns != newest) std::abort();
    if (!untimed && p.skew_ns != newest - oldest) std::abort();
    ++formed;
  };
  // A time from 2025 on, moved by each record: a step (any sign) in µs, or in ns
  // when the record's top bit is set; rarely no time.
  std::int64_t t = 1'765'000'000'000'000'000;
  while (in.n >= 3) {
    const auto op = in.take<std::uint8_t>();
    const auto step = in.take<std::int16_t>();
    const std::int64_t time = op % 31 == 30 ? toolpose::can::kNoTimestamp
                                            : (t += std::int64_t{step} * (op & 0x80 ? 1 : 1000));
    const std::size_t before = formed;
    const std::size_t bound = a.holding() ? 2 * PoseAssembler::kHoldFrames + 2 : 2;
    if (op % 31 == 29) {
      a.sync(time, on_pose);
    } else if (op % 31 == 28) {
      if (time != toolpose::can::kNoTimestamp) a.advance_to(time, on_pose);
    } else {
      const AxisSample s{static_cast<int>(op % axes), static_cast<double>(op), false};
      a.add_frame(time, std::span<const AxisSample>(&s, 1), on_pose);
    }
    if (formed - before > bound) std::abort();
  }
  a.finish(on_pose);
  if (a.poses() != formed) std::abort();
  return 0;
}
