#pragma once
/// The small interface between frame sources (SocketCAN, replay) and whoever consumes frames, and
/// the clock sources use, so tests can drive both without sockets or sleeps.

#include <cstdint>
#include <span>
#include <string_view>

#include "toolpose/can/frame.hpp"

namespace toolpose::can {

enum class SourceState {
  up,        ///< frames flow (or can flow)
  down,      ///< the interface exists but is down (ENETDOWN)
  missing,   ///< the interface does not exist (yet), or CAN is unavailable
  finished,  ///< a replay reached its end
};

std::string_view to_string(SourceState state);

/// Receives what a source produces. Called from the source's thread (replay) or executor
/// (SocketCAN); implementations must not block for long.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  /// A batch of frames in arrival order.
  virtual void on_frames(std::span<const CanFrame> frames) = 0;
  /// The source's state changed; `detail` says why (for logs and /healthz).
  virtual void on_state(SourceState state, std::string_view detail) = 0;
  /// Frames lost before they reached the source (kernel receive queue overflow): a delta.
  virtual void on_dropped(std::uint64_t frames) { (void)frames; }
  /// The clock a live source stamps its frames from ("hardware" or "software", docs/interface.md,
  /// "One clock per source"), with the frames restamped since the last call (they lacked that
  /// clock's stamp) and those whose time was held back so that times never go backwards.
  virtual void on_clock(std::string_view timestamps, std::uint64_t restamped,
                        std::uint64_t held_back) {
    (void)timestamps;
    (void)restamped;
    (void)held_back;
  }
  /// The source's clock stepped back by `step_ns` (docs/interface.md, "Running unattended"):
  /// times go on shifted by `shift_ns` in all since the start.
  virtual void on_clock_step(std::int64_t step_ns, std::int64_t shift_ns) {
    (void)step_ns;
    (void)shift_ns;
  }
  /// A malformed line in a replayed file.
  virtual void on_malformed(std::uint64_t line, std::string_view reason) {
    (void)line;
    (void)reason;
  }
};

/// Time for pacing, injected so tests do not sleep.
class Clock {
 public:
  virtual ~Clock() = default;
  /// Monotonic nanoseconds.
  virtual std::int64_t now_ns() = 0;
  /// Waits until now_ns() ≥ t_ns. An implementation may return early: the service's clock does
  /// when its source runner stops; SteadyClock never does.
  virtual void sleep_until(std::int64_t t_ns) = 0;
};

/// The real monotonic clock.
class SteadyClock : public Clock {
 public:
  std::int64_t now_ns() override;
  void sleep_until(std::int64_t t_ns) override;
};

/// Wall-clock time now, ns since the Unix epoch (for frames without a kernel timestamp).
std::int64_t realtime_now_ns();

}  // namespace toolpose::can
