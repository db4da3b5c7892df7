// systemd's notification protocol, the source heartbeat and the guarded I/O loop
// (docs/interface.md, "Running unattended").
#include "toolpose/service/systemd.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>

namespace toolpose::service {
namespace {

// A notify socket of the test's own, as systemd binds one.
class NotifySocket {
 public:
  NotifySocket() {
    path_ = (std::filesystem::temp_directory_path() /
             ("toolpose-notify-" + std::to_string(getpid()) + "-" + std::to_string(++count_)))
                .string();
    std::filesystem::remove(path_);
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    path_.copy(addr.sun_path, sizeof addr.sun_path - 1);
    EXPECT_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  }
  ~NotifySocket() {
    close(fd_);
    std::filesystem::remove(path_);
  }
  const std::string& path() const { return path_; }
  std::vector<std::string> messages() {
    std::vector<std::string> out;
    char buf[4096];
    for (ssize_t n; (n = recv(fd_, buf, sizeof buf, 0)) > 0;) out.emplace_back(buf, n);
    return out;
  }

 private:
  static inline int count_ = 0;
  std::string path_;
  int fd_ = -1;
};

TEST(SystemdNotifier, SendsOneDatagramPerMessageAndNothingWithoutTheSocket) {
  NotifySocket socket;
  SystemdNotifier notifier(socket.path(), std::nullopt);
  EXPECT_TRUE(notifier.enabled());
  EXPECT_TRUE(notifier.notify("READY=1\nSTATUS=up\n"));
  EXPECT_EQ(socket.messages(), (std::vector<std::string>{"READY=1\nSTATUS=up\n"}));
  SystemdNotifier none;
  EXPECT_FALSE(none.enabled());
  EXPECT_FALSE(none.notify("READY=1"));
}

TEST(SystemdNotifier, ReadsTheEnvironmentAsSystemdSetsIt) {
  setenv("NOTIFY_SOCKET", "/run/systemd/notify", 1);
  setenv("WATCHDOG_USEC", "3000000", 1);
  unsetenv("WATCHDOG_PID");
  SystemdNotifier n = SystemdNotifier::from_environment();
  EXPECT_TRUE(n.enabled());
  ASSERT_TRUE(n.watchdog());
  EXPECT_EQ(*n.watchdog(), std::chrono::seconds(3));
  setenv("WATCHDOG_PID", std::to_string(getpid() + 1).c_str(), 1);  // another process's
  EXPECT_FALSE(SystemdNotifier::from_environment().watchdog());
  setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
  EXPECT_TRUE(SystemdNotifier::from_environment().watchdog());
  unsetenv("NOTIFY_SOCKET");
  EXPECT_FALSE(SystemdNotifier::from_environment().enabled());
  unsetenv("WATCHDOG_USEC");
  unsetenv("WATCHDOG_PID");
}

TEST(Heartbeat, AliveWhileItBeatsAndOnceItEnded) {
  Heartbeat h;
  h.beat(1'000);
  EXPECT_TRUE(h.alive(1'500, 500));
  EXPECT_FALSE(h.alive(1'501, 500));
  h.ended();
  EXPECT_TRUE(h.alive(1'000'000, 500));
}

// WATCHDOG=1 goes out only while the sources say they turn; a source that stops turning
// withholds it, and it comes back when the source turns again.
TEST(ServiceWatch, WatchdogOnlyWhileTheSourcesTurn) {
  NotifySocket socket;
  boost::asio::io_context io;
  bool alive = true;
  ServiceWatch watch(io, SystemdNotifier(socket.path(), std::chrono::milliseconds(40)),
                     {[&](std::int64_t, std::int64_t) { return alive; }, [] { return "up"; }});
  watch.ready();
  auto count_watchdogs = [&] {
    std::size_t n = 0;
    for (const std::string& m : socket.messages()) n += m.find("WATCHDOG=1") != std::string::npos;
    return n;
  };
  io.run_for(std::chrono::milliseconds(200));
  const std::size_t turning = count_watchdogs();
  EXPECT_GE(turning, 3u);  // every 20 ms, less what a loaded machine delays
  alive = false;
  io.restart();
  io.run_for(std::chrono::milliseconds(200));
  EXPECT_EQ(count_watchdogs(), 0u);
  alive = true;
  io.restart();
  io.run_for(std::chrono::milliseconds(200));
  EXPECT_GE(count_watchdogs(), 1u);
  watch.stopping();
  const std::vector<std::string> last = socket.messages();
  ASSERT_FALSE(last.empty());
  EXPECT_EQ(last.back().rfind("STOPPING=1", 0), 0u);
}

TEST(RunGuarded, AHandlerThatThrowsIsToldAndTheLoopGoesOn) {
  boost::asio::io_context io;
  std::vector<std::string> errors;
  bool later = false;
  boost::asio::post(io, [] { throw std::runtime_error("boom"); });
  boost::asio::post(io, [&] { later = true; });
  run_guarded(io, [&](const char* what) { errors.emplace_back(what); });
  EXPECT_EQ(errors, (std::vector<std::string>{"boom"}));
  EXPECT_TRUE(later);
}

TEST(RunGuarded, OutOfMemoryEndsIt) {
  boost::asio::io_context io;
  boost::asio::post(io, [] { throw std::bad_alloc(); });
  EXPECT_THROW(run_guarded(io, [](const char*) { FAIL() << "bad_alloc is not served on"; }),
               std::bad_alloc);
}

}  // namespace
}  // namespace toolpose::service
