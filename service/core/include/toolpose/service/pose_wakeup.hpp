#pragma once
// How a sink on a thread of its own is woken for new poses (core: the sinks that run a thread use
// it): the telemetry's pose listener writes an eventfd the thread polls — only while the thread
// says it waits for a pose, so that the data path makes no system call otherwise (an atomic
// exchange).

#include <sys/eventfd.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

#include "toolpose/service/telemetry.hpp"

namespace toolpose::service {

class PoseWakeup {
 public:
  /// Registers the listener: construct before the data path starts.
  explicit PoseWakeup(Telemetry& telemetry) : telemetry_(telemetry) {
    fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (fd_ < 0) throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
    listener_ = telemetry_.add_pose_listener([this] {
      if (!want_.exchange(false, std::memory_order_acq_rel)) return;
      wake();  // non-blocking; a full counter still wakes
    });
  }
  ~PoseWakeup() { close(fd_); }
  PoseWakeup(const PoseWakeup&) = delete;
  PoseWakeup& operator=(const PoseWakeup&) = delete;

  /// The descriptor to poll for POLLIN.
  int fd() const { return fd_; }
  /// Whether the thread waits for a pose. Say it before looking at the history: a pose published
  /// after the look still wakes the thread.
  void want(bool waiting) {
    want_.store(waiting, std::memory_order_release);
    if (waiting) telemetry_.poses_taken(listener_);
  }
  /// After poll said POLLIN.
  void drain() {
    std::uint64_t n;
    (void)!read(fd_, &n, sizeof n);
  }
  /// From any thread (a stop, say).
  void wake() {
    const std::uint64_t one = 1;
    (void)!write(fd_, &one, sizeof one);
  }

 private:
  Telemetry& telemetry_;
  int fd_ = -1;
  std::size_t listener_ = 0;
  std::atomic<bool> want_{false};
};

}  // namespace toolpose::service
