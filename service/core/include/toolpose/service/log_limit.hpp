#pragma once
/// Logs that never flood (docs/interface.md, "Running unattended"): a warning that repeats — a
/// refused token, a malformed MQTT command, an SHDR agent refused or dropped, a failed TLS
/// handshake, a failed publish — is logged at most once a second per kind, and the next line of
/// that kind says how many were not logged. One limiter for the whole service, thread-safe.

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include <spdlog/spdlog.h>

namespace toolpose::service {

class LogLimiter {
 public:
  using Clock = std::chrono::steady_clock;
  explicit LogLimiter(Clock::duration interval = std::chrono::seconds(1)) : interval_(interval) {}
  /// May a line of `kind` be logged at `now`? When it may, `unlogged` is how many of that kind
  /// were held back since the last one logged; when not, the line is counted.
  bool allow(std::string_view kind, Clock::time_point now, std::uint64_t& unlogged);
  /// Held back so far, of every kind (for /metrics).
  std::uint64_t suppressed() const;

 private:
  struct Kind {
    std::string name;
    Clock::time_point last{};
    std::uint64_t held = 0;
    bool logged = false;
  };
  Clock::duration interval_;
  mutable std::mutex mutex_;
  std::vector<Kind> kinds_;  // few: a linear look is fastest
  std::uint64_t suppressed_ = 0;
};

/// The service's one limiter.
LogLimiter& log_limiter();

/// A line of `kind` at `level` through the service's limiter: ` (N more not logged ...)` is
/// added when lines of its kind were held back since the last one.
template <class... Args>
void log_limited(spdlog::level::level_enum level, std::string_view kind,
                 fmt::format_string<Args...> format, Args&&... args) {
  std::uint64_t unlogged = 0;
  if (!log_limiter().allow(kind, LogLimiter::Clock::now(), unlogged)) return;
  std::string line = fmt::format(format, std::forward<Args>(args)...);
  if (unlogged > 0) line += fmt::format(" ({} more not logged in the last second)", unlogged);
  spdlog::log(level, "{}", line);
}
template <class... Args>
void warn_limited(std::string_view kind, fmt::format_string<Args...> format, Args&&... args) {
  log_limited(spdlog::level::warn, kind, format, std::forward<Args>(args)...);
}
template <class... Args>
void info_limited(std::string_view kind, fmt::format_string<Args...> format, Args&&... args) {
  log_limited(spdlog::level::info, kind, format, std::forward<Args>(args)...);
}

}  // namespace toolpose::service
