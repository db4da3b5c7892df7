#include "toolpose/can/source.hpp"

#include <chrono>
#include <thread>

namespace toolpose::can {

std::string_view to_string(SourceState state) {
  switch (state) {
    case SourceState::up:
      return "up";
    case SourceState::down:
      return "down";
    case SourceState::missing:
      return "missing";
    case SourceState::finished:
      return "finished";
  }
  return "unknown";
}

std::int64_t SteadyClock::now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void SteadyClock::sleep_until(std::int64_t t_ns) {
  std::this_thread::sleep_until(
      std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t_ns)));
}

std::int64_t realtime_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace toolpose::can
