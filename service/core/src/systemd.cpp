#include "toolpose/service/systemd.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <new>

#include <spdlog/spdlog.h>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>

namespace toolpose::service {

namespace {

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

SystemdNotifier SystemdNotifier::from_environment() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  if (socket == nullptr || *socket == '\0') return {};
  std::optional<std::chrono::microseconds> watchdog;
  if (const char* usec = std::getenv("WATCHDOG_USEC")) {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(usec, &end, 10);
    bool ours = true;
    if (const char* pid = std::getenv("WATCHDOG_PID"); pid != nullptr && *pid != '\0')
      ours = std::strtoll(pid, nullptr, 10) == static_cast<long long>(::getpid());
    if (end != usec && *end == '\0' && v > 0 && ours)
      watchdog = std::chrono::microseconds(static_cast<std::int64_t>(v));
  }
  return SystemdNotifier(socket, watchdog);
}

bool SystemdNotifier::notify(std::string_view state) const {
  if (socket_.empty()) return false;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (socket_.size() >= sizeof addr.sun_path) {
    spdlog::debug("systemd: NOTIFY_SOCKET is too long");
    return false;
  }
  std::memcpy(addr.sun_path, socket_.data(), socket_.size());
  if (addr.sun_path[0] == '@') addr.sun_path[0] = '\0';  // the abstract namespace
  const socklen_t len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + socket_.size());
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  const ssize_t n = ::sendto(fd, state.data(), state.size(), MSG_NOSIGNAL,
                             reinterpret_cast<const sockaddr*>(&addr), len);
  const int err = errno;
  ::close(fd);
  if (n < 0) spdlog::debug("systemd: notify: {}", std::strerror(err));
  return n == static_cast<ssize_t>(state.size());
}

struct ServiceWatch::Impl : std::enable_shared_from_this<ServiceWatch::Impl> {
  Impl(boost::asio::io_context& io, SystemdNotifier n, Hooks h)
      : timer(io), notifier(std::move(n)), hooks(std::move(h)) {}
  boost::asio::steady_timer timer;
  SystemdNotifier notifier;
  Hooks hooks;
  bool stopped = false;
  bool withheld = false;  // the log said the watchdog is withheld
  std::chrono::steady_clock::time_point last_status{};

  std::chrono::steady_clock::duration interval() const {
    constexpr std::chrono::steady_clock::duration kStatus = std::chrono::seconds(5);
    if (!notifier.watchdog()) return kStatus;
    return std::min<std::chrono::steady_clock::duration>(kStatus, *notifier.watchdog() / 2);
  }

  void turn() {
    const auto now = std::chrono::steady_clock::now();
    std::string message;
    if (notifier.watchdog()) {
      const std::int64_t max_age =
          std::chrono::duration_cast<std::chrono::nanoseconds>(*notifier.watchdog()).count();
      if (hooks.sources_alive(steady_ns(), max_age)) {
        message = "WATCHDOG=1\n";
        if (withheld) spdlog::info("watchdog: every source thread turns again");
        withheld = false;
      } else if (!withheld) {
        withheld = true;
        spdlog::error("watchdog: a source thread has not turned for {} ms: WATCHDOG=1 withheld",
                      max_age / 1'000'000);
      }
    }
    if (now - last_status >= std::chrono::seconds(5)) {
      last_status = now;
      message += "STATUS=" + hooks.status() + "\n";
    }
    if (!message.empty()) notifier.notify(message);
    arm();
  }

  void arm() {
    timer.expires_after(interval());
    timer.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
      if (ec || self->stopped) return;
      self->turn();
    });
  }
};

ServiceWatch::ServiceWatch(boost::asio::io_context& io, SystemdNotifier notifier, Hooks hooks)
    : impl_(std::make_shared<Impl>(io, std::move(notifier), std::move(hooks))) {}

ServiceWatch::~ServiceWatch() {
  impl_->stopped = true;
  impl_->timer.cancel();
}

void ServiceWatch::ready() {
  if (!impl_->notifier.enabled()) return;
  impl_->last_status = std::chrono::steady_clock::now();
  impl_->notifier.notify("READY=1\nSTATUS=" + impl_->hooks.status() + "\n");
  if (impl_->notifier.watchdog()) {
    spdlog::info(
        "systemd: watchdog every {} ms",
        std::chrono::duration_cast<std::chrono::milliseconds>(*impl_->notifier.watchdog()).count());
  }
  impl_->arm();
}

void ServiceWatch::stopping() {
  impl_->stopped = true;
  impl_->timer.cancel();
  impl_->notifier.notify("STOPPING=1\nSTATUS=stopping\n");
}

void run_guarded(boost::asio::io_context& io, const std::function<void(const char*)>& on_error) {
  for (;;) {
    try {
      io.run();
      return;
    } catch (const std::bad_alloc&) {
      throw;
    } catch (const std::exception& e) {
      on_error(e.what());
    } catch (...) {
      on_error("an exception that is no std::exception");
    }
  }
}

}  // namespace toolpose::service
