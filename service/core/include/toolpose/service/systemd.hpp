#pragma once
/// systemd's notification protocol (docs/interface.md, "Running unattended"): READY=1 once the
/// ports listen, STATUS= lines, STOPPING=1 on a stop, and WATCHDOG=1 only while the I/O thread
/// and every source thread turn. Spoken directly: one datagram to $NOTIFY_SOCKET per message (no
/// libsystemd). Without NOTIFY_SOCKET every call is a no-op.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace boost::asio {
class io_context;
}

namespace toolpose::service {

class SystemdNotifier {
 public:
  SystemdNotifier() = default;
  /// From the environment: NOTIFY_SOCKET (a path, or `@name` in the abstract namespace),
  /// WATCHDOG_USEC, and WATCHDOG_PID (when it is set and names another process, no watchdog).
  static SystemdNotifier from_environment();
  SystemdNotifier(std::string socket_path, std::optional<std::chrono::microseconds> watchdog)
      : socket_(std::move(socket_path)), watchdog_(watchdog) {}

  bool enabled() const { return !socket_.empty(); }
  /// The unit's WatchdogSec=, when it set one.
  std::optional<std::chrono::microseconds> watchdog() const { return watchdog_; }
  /// Sends `state` (lines like `READY=1`); false when it could not be sent (said at debug level).
  bool notify(std::string_view state) const;

 private:
  std::string socket_;
  std::optional<std::chrono::microseconds> watchdog_;
};

/// When a thread last turned (steady clock ns); the thread beats, the watchdog reads.
class Heartbeat {
 public:
  void beat(std::int64_t now_ns) { last_.store(now_ns, std::memory_order_relaxed); }
  /// The thread ended on its own (a replay that finished): it counts as alive.
  void ended() { ended_.store(true, std::memory_order_relaxed); }
  /// Alive when it beat within `max_age_ns` of `now_ns`, or ended.
  bool alive(std::int64_t now_ns, std::int64_t max_age_ns) const {
    return ended_.load(std::memory_order_relaxed) ||
           now_ns - last_.load(std::memory_order_relaxed) <= max_age_ns;
  }

 private:
  std::atomic<std::int64_t> last_{0};
  std::atomic<bool> ended_{false};
};

/// The service's side of the protocol, on the I/O thread: a timer every half WatchdogSec (and
/// every 5 s for STATUS=) that sends WATCHDOG=1 only when `sources_alive` says so — the timer
/// firing shows the I/O thread turns. A source thread that stops turning is said once in the log.
class ServiceWatch {
 public:
  struct Hooks {
    std::function<bool(std::int64_t steady_now_ns, std::int64_t max_age_ns)> sources_alive;
    std::function<std::string()> status;  ///< the STATUS= text
  };
  ServiceWatch(boost::asio::io_context& io, SystemdNotifier notifier, Hooks hooks);
  ~ServiceWatch();
  /// READY=1 with the first STATUS=, and the timer.
  void ready();
  /// STOPPING=1; the timer stops.
  void stopping();

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

/// Runs `io` until it has no more work, as io_context::run, but an exception out of a handler
/// does not end it: `on_error` is told (the service logs and counts it) and the loop goes on.
/// std::bad_alloc is rethrown: out of memory, the service ends with a clear message.
void run_guarded(boost::asio::io_context& io, const std::function<void(const char*)>& on_error);

}  // namespace toolpose::service
