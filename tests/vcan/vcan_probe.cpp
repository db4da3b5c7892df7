// vcan_probe IFACE COUNT TIMEOUT_MS — receives COUNT frames through the SocketCAN source and prints
// them as candump log lines (with the kernel's timestamps), then `RECEIVED n`. Prints `READY` as
// soon as the socket is bound. For the tests that run inside the user-mode Linux guest.
#include <array>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>

#include "toolpose/can/candump.hpp"
#include "toolpose/can/socketcan_source.hpp"

namespace {

struct PrintingSink : toolpose::can::FrameSink {
  long wanted = 0;
  long received = 0;
  boost::asio::io_context* io = nullptr;
  void on_frames(std::span<const toolpose::can::CanFrame> frames) override {
    std::array<char, toolpose::can::kMaxLogLineLength> line;
    for (const auto& f : frames) {
      std::fwrite(line.data(), 1, toolpose::can::format_log_line(f, line), stdout);
      if (++received >= wanted) io->stop();
    }
    std::fflush(stdout);
  }
  void on_state(toolpose::can::SourceState s, std::string_view detail) override {
    if (s == toolpose::can::SourceState::up) std::printf("READY\n");
    std::fprintf(stderr, "state %s: %.*s\n", std::string(toolpose::can::to_string(s)).c_str(),
                 static_cast<int>(detail.size()), detail.data());
    std::fflush(stdout);
  }
};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: vcan_probe IFACE COUNT TIMEOUT_MS\n");
    return 2;
  }
  boost::asio::io_context io;
  PrintingSink sink;
  sink.wanted = std::atol(argv[2]);
  sink.io = &io;
  toolpose::can::SocketCanOptions options;
  options.interface = argv[1];
  toolpose::can::SocketCanSource source(io, options, sink);
  boost::asio::steady_timer timeout(io, std::chrono::milliseconds(std::atol(argv[3])));
  timeout.async_wait([&](const boost::system::error_code& ec) {
    if (!ec) io.stop();
  });
  source.start();
  io.run();
  std::printf("RECEIVED %ld\n", sink.received);
  return sink.received >= sink.wanted ? 0 : 1;
}
