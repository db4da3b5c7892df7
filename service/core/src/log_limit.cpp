#include "toolpose/service/log_limit.hpp"

namespace toolpose::service {

bool LogLimiter::allow(std::string_view kind, Clock::time_point now, std::uint64_t& unlogged) {
  std::lock_guard lock(mutex_);
  Kind* k = nullptr;
  for (Kind& candidate : kinds_) {
    if (candidate.name == kind) k = &candidate;
  }
  if (k == nullptr) k = &kinds_.emplace_back(Kind{std::string(kind)});
  if (k->logged && now - k->last < interval_) {
    ++k->held;
    ++suppressed_;
    return false;
  }
  unlogged = k->held;
  k->held = 0;
  k->last = now;
  k->logged = true;
  return true;
}

std::uint64_t LogLimiter::suppressed() const {
  std::lock_guard lock(mutex_);
  return suppressed_;
}

LogLimiter& log_limiter() {
  static LogLimiter limiter;
  return limiter;
}

}  // namespace toolpose::service
