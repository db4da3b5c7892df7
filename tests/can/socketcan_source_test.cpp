#include "toolpose/can/socketcan_source.hpp"

#include <sys/socket.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <boost/asio/io_context.hpp>

namespace toolpose::can {
namespace {

struct RecordingSink : FrameSink {
  std::vector<CanFrame> frames;
  std::vector<std::pair<SourceState, std::string>> states;
  std::uint64_t dropped = 0;
  void on_frames(std::span<const CanFrame> f) override {
    frames.insert(frames.end(), f.begin(), f.end());
  }
  void on_state(SourceState s, std::string_view d) override {
    states.emplace_back(s, std::string(d));
  }
  void on_dropped(std::uint64_t n) override { dropped += n; }
  std::string clock;
  std::uint64_t restamped = 0, held_back = 0;
  void on_clock(std::string_view c, std::uint64_t r, std::uint64_t h) override {
    clock = c;
    restamped += r;
    held_back += h;
  }
};

// The kernel's struct can_frame, written byte by byte: can_id (LE), len, pad, res0, len8_dlc,
// then 8 data bytes.
std::vector<std::uint8_t> classic_struct(std::uint32_t can_id, std::vector<std::uint8_t> data) {
  std::vector<std::uint8_t> b(16, 0);
  std::memcpy(b.data(), &can_id, 4);
  b[4] = static_cast<std::uint8_t>(data.size());
  std::copy(data.begin(), data.end(), b.begin() + 8);
  return b;
}

// struct canfd_frame: can_id, len, flags, res0, res1, 64 data bytes.
std::vector<std::uint8_t> fd_struct(std::uint32_t can_id, std::uint8_t flags,
                                    std::vector<std::uint8_t> data) {
  std::vector<std::uint8_t> b(72, 0);
  std::memcpy(b.data(), &can_id, 4);
  b[4] = static_cast<std::uint8_t>(data.size());
  b[5] = flags;
  std::copy(data.begin(), data.end(), b.begin() + 8);
  return b;
}

class SocketPair : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, fds_), 0);
  }
  void TearDown() override {
    if (fds_[1] >= 0) close(fds_[1]);
  }
  void send(const std::vector<std::uint8_t>& bytes) {
    ASSERT_EQ(write(fds_[1], bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  }
  // Runs the io_context until `done` or a generous deadline (it never waits on a clock otherwise).
  template <class Done>
  void run_until(boost::asio::io_context& io, Done done) {
    for (int i = 0; i < 1000 && !done(); ++i) io.run_one_for(std::chrono::milliseconds(10));
  }
  int fds_[2] = {-1, -1};
};

TEST_F(SocketPair, DeliversClassicAndFdFrames) {
  boost::asio::io_context io;
  RecordingSink sink;
  SocketCanSource source(io, fds_[0], "vcan0", sink);
  source.start();
  send(classic_struct(0x181, {0x80, 0x1A, 0x06, 0x00}));
  send(classic_struct(0x12345678u | 0x80000000u, {1, 2, 3}));   // CAN_EFF_FLAG
  send(classic_struct(0x123u | 0x40000000u, {}));               // CAN_RTR_FLAG
  send(classic_struct(0x20000004u, {0, 4, 0, 0, 0, 0, 0, 0}));  // CAN_ERR_FLAG
  std::vector<std::uint8_t> twelve(12);
  for (int i = 0; i < 12; ++i) twelve[i] = static_cast<std::uint8_t>(i);
  send(fd_struct(0x183, 0x01, twelve));  // CANFD_BRS
  run_until(io, [&] { return sink.frames.size() == 5; });
  ASSERT_EQ(sink.frames.size(), 5u);
  EXPECT_EQ(sink.frames[0].id, 0x181u);
  EXPECT_EQ(sink.frames[0].length, 4);
  EXPECT_EQ(sink.frames[0].data[1], 0x1A);
  EXPECT_EQ(sink.frames[0].interface_name(), "vcan0");
  EXPECT_GT(sink.frames[0].timestamp_ns, 1'600'000'000'000'000'000);  // wall clock fallback
  EXPECT_TRUE(sink.frames[1].extended);
  EXPECT_EQ(sink.frames[1].id, 0x12345678u);
  EXPECT_TRUE(sink.frames[2].remote);
  EXPECT_TRUE(sink.frames[3].error);
  EXPECT_EQ(sink.frames[3].id, 4u);
  EXPECT_TRUE(sink.frames[4].fd);
  EXPECT_TRUE(sink.frames[4].brs);
  EXPECT_EQ(sink.frames[4].length, 12);
  EXPECT_EQ(sink.frames[4].data[11], 11);
  EXPECT_EQ(source.frames(), 5u);
  EXPECT_EQ(source.error_frames(), 1u);
  ASSERT_FALSE(sink.states.empty());
  EXPECT_EQ(sink.states.front().first, SourceState::up);
}

// Receives for real from the socketpair, then adds the control messages the kernel would send.
struct InjectingReceive {
  std::vector<std::int64_t> software_ns;   // per message; 0 = none
  std::vector<std::int64_t> hardware_ns;   // per message; 0 = none
  std::vector<std::int64_t> drop_counter;  // per message; −1 = none
  std::size_t next = 0;
  int fail_with = 0;  // errno to return once

  int operator()(int fd, mmsghdr* msgs, unsigned count) {
    if (fail_with) {
      errno = fail_with;
      fail_with = 0;
      return -1;
    }
    const int n = recvmmsg(fd, msgs, count, MSG_DONTWAIT, nullptr);
    for (int i = 0; i < n; ++i, ++next) {
      msghdr& h = msgs[i].msg_hdr;
      auto* base = static_cast<unsigned char*>(h.msg_control);
      std::size_t used = 0;
      auto add = [&](int type, const void* data, std::size_t len) {
        auto* c = reinterpret_cast<cmsghdr*>(base + used);
        c->cmsg_level = SOL_SOCKET;
        c->cmsg_type = type;
        c->cmsg_len = CMSG_LEN(len);
        std::memcpy(CMSG_DATA(c), data, len);
        used += CMSG_SPACE(len);
      };
      if (next < software_ns.size() && software_ns[next]) {
        const timespec t{software_ns[next] / 1'000'000'000, software_ns[next] % 1'000'000'000};
        add(SO_TIMESTAMPNS, &t, sizeof t);
      }
      if (next < hardware_ns.size() && hardware_ns[next]) {
        timespec three[3] = {};
        three[2] = {hardware_ns[next] / 1'000'000'000, hardware_ns[next] % 1'000'000'000};
        add(SO_TIMESTAMPING, three, sizeof three);
      }
      if (next < drop_counter.size() && drop_counter[next] >= 0) {
        const auto c = static_cast<std::uint32_t>(drop_counter[next]);
        add(SO_RXQ_OVFL, &c, sizeof c);
      }
      h.msg_controllen = used;
    }
    return n;
  }
};

TEST_F(SocketPair, KernelTimestampsHardwareFirst) {
  boost::asio::io_context io;
  RecordingSink sink;
  auto inject = std::make_shared<InjectingReceive>();
  inject->software_ns = {1765000000000125000, 1765000000000200000};
  inject->hardware_ns = {0, 1765000000000199000};
  SocketCanSource source(io, fds_[0], "can0", sink,
                         [inject](int fd, mmsghdr* m, unsigned n) { return (*inject)(fd, m, n); });
  source.start();
  send(classic_struct(0x181, {1}));
  send(classic_struct(0x182, {2}));
  run_until(io, [&] { return sink.frames.size() == 2; });
  ASSERT_EQ(sink.frames.size(), 2u);
  // One clock per source: the first frame had no hardware stamp, so the software clock times
  // every frame, the second's hardware stamp notwithstanding.
  EXPECT_EQ(sink.frames[0].timestamp_ns, 1765000000000125000);
  EXPECT_EQ(sink.frames[1].timestamp_ns, 1765000000000200000);
  EXPECT_STREQ(source.clock().name(), "software");
  EXPECT_EQ(source.clock().restamped(), 0u);
}

TEST_F(SocketPair, TheFirstFramesHardwareStampChoosesTheHardwareClockForAll) {
  boost::asio::io_context io;
  RecordingSink sink;
  auto inject = std::make_shared<InjectingReceive>();
  // Hardware and software 1 ms apart on the first frame; the second lacks its hardware stamp
  // (restamped from its software stamp in the hardware domain); the third is stamped before the
  // second (held back to it).
  inject->software_ns = {1765000000001000000, 1765000000001400000, 1765000000001500000};
  inject->hardware_ns = {1765000000000000000, 0, 1765000000000200000};
  SocketCanSource source(io, fds_[0], "can0", sink,
                         [inject](int fd, mmsghdr* m, unsigned n) { return (*inject)(fd, m, n); });
  source.start();
  for (int i = 0; i < 3; ++i) send(classic_struct(0x181, {static_cast<std::uint8_t>(i)}));
  run_until(io, [&] { return sink.frames.size() == 3; });
  ASSERT_EQ(sink.frames.size(), 3u);
  EXPECT_EQ(sink.frames[0].timestamp_ns, 1765000000000000000);
  EXPECT_EQ(sink.frames[1].timestamp_ns, 1765000000000400000);  // 1.4 ms software − 1 ms
  EXPECT_EQ(sink.frames[2].timestamp_ns, 1765000000000400000);  // never backwards
  EXPECT_STREQ(source.clock().name(), "hardware");
  EXPECT_EQ(source.clock().restamped(), 1u);
  EXPECT_EQ(source.clock().held_back(), 1u);
  EXPECT_EQ(sink.clock, "hardware");
  EXPECT_EQ(sink.restamped, 1u);
  EXPECT_EQ(sink.held_back, 1u);
}

TEST_F(SocketPair, AnExceptionFromTheSinkLeavesASourceThatRecoversAsDown) {
  boost::asio::io_context io;
  struct Throwing : RecordingSink {
    void on_frames(std::span<const CanFrame> f) override {
      RecordingSink::on_frames(f);
      throw std::runtime_error("the data path failed");
    }
  } sink;
  SocketCanSource source(io, fds_[0], "can0", sink);
  source.start();
  send(classic_struct(0x181, {1}));
  EXPECT_THROW(io.run(), std::runtime_error);  // what the runner catches
  io.restart();
  source.recover("can0: the source failed: the data path failed");
  ASSERT_FALSE(sink.states.empty());
  EXPECT_EQ(sink.states.back().first, SourceState::down);
  EXPECT_EQ(sink.states.back().second, "can0: the source failed: the data path failed (retrying)");
  io.run_for(std::chrono::milliseconds(20));  // the queued handlers run against a live source
  EXPECT_EQ(sink.frames.size(), 1u);
}

TEST(FrameClock, ASoftwareClockWithoutStampsTakesTheWallClockAndCountsIt) {
  FrameClock c;
  int wall_reads = 0;
  auto wall = [&] {
    ++wall_reads;
    return std::int64_t{1765000000000000000};
  };
  EXPECT_EQ(c.stamp({0, 0}, wall), 1765000000000000000);
  EXPECT_EQ(c.stamp({1764000000000000000, 0}, wall), 1765000000000000000);  // held back
  EXPECT_EQ(wall_reads, 1);
  EXPECT_STREQ(c.name(), "software");
  EXPECT_EQ(c.restamped(), 1u);
  EXPECT_EQ(c.held_back(), 1u);
}

// A step back of CLOCK_REALTIME (NTP, an operator): the times go on from the last one at the
// clock's rate, shifted by the step, instead of standing still until the clock catches up.
TEST(FrameClock, AStepBackShiftsTheTimesThatFollowAndIsCountedOnce) {
  FrameClock c;
  auto wall = [] { return std::int64_t{0}; };
  const std::int64_t t0 = 1765000000000000000;
  EXPECT_EQ(c.stamp({t0, 0}, wall), t0);
  EXPECT_EQ(c.stamp({t0 + 1'000'000, 0}, wall), t0 + 1'000'000);
  // The clock steps back an hour between two frames 1 ms apart.
  const std::int64_t hour = 3'600'000'000'000;
  EXPECT_EQ(c.stamp({t0 + 2'000'000 - hour, 0}, wall), t0 + 1'000'000);  // the step's frame
  EXPECT_EQ(c.stamp({t0 + 3'000'000 - hour, 0}, wall), t0 + 2'000'000);  // on at the clock's rate
  EXPECT_EQ(c.steps(), 1u);
  EXPECT_EQ(c.last_step_ns(), hour - 1'000'000);
  EXPECT_EQ(c.shift_ns(), hour - 1'000'000);
  // A small reorder (under kStep_ns) is held back as before, not a step.
  EXPECT_EQ(c.stamp({t0 + 2'500'000 - hour, 0}, wall), t0 + 2'000'000);
  EXPECT_EQ(c.steps(), 1u);
  EXPECT_EQ(c.held_back(), 2u);
}

TEST_F(SocketPair, DropCounterIsCumulativeSoDeltasAreReported) {
  boost::asio::io_context io;
  RecordingSink sink;
  auto inject = std::make_shared<InjectingReceive>();
  inject->drop_counter = {0, 0, 3, 3, 10};
  SocketCanSource source(io, fds_[0], "can0", sink,
                         [inject](int fd, mmsghdr* m, unsigned n) { return (*inject)(fd, m, n); });
  source.start();
  for (int i = 0; i < 5; ++i) send(classic_struct(0x181, {static_cast<std::uint8_t>(i)}));
  run_until(io, [&] { return sink.frames.size() == 5; });
  EXPECT_EQ(sink.dropped, 10u);  // 0 → 3 → 10: deltas 3 and 7, never 3 + 3 + 10
  EXPECT_EQ(source.dropped(), 10u);
}

TEST_F(SocketPair, DropCounterThatWrapsAt32BitsIsCountedAcrossTheWrap) {
  boost::asio::io_context io;
  RecordingSink sink;
  auto inject = std::make_shared<InjectingReceive>();
  inject->drop_counter = {0xFFFFFFF0, 0xFFFFFFFE, 0x00000004};  // 14, then 6 across the wrap
  SocketCanSource source(io, fds_[0], "can0", sink,
                         [inject](int fd, mmsghdr* m, unsigned n) { return (*inject)(fd, m, n); });
  source.start();
  for (int i = 0; i < 3; ++i) send(classic_struct(0x181, {static_cast<std::uint8_t>(i)}));
  run_until(io, [&] { return sink.frames.size() == 3; });
  EXPECT_EQ(sink.dropped, std::uint64_t{0xFFFFFFF0} + 14 + 6);  // the first: drops since the open
  EXPECT_EQ(source.dropped(), std::uint64_t{0xFFFFFFF0} + 20);
}

TEST_F(SocketPair, NetworkDownReportsDownUntilFramesFlowAgain) {
  boost::asio::io_context io;
  RecordingSink sink;
  auto inject = std::make_shared<InjectingReceive>();
  inject->fail_with = ENETDOWN;
  SocketCanSource source(io, fds_[0], "can0", sink,
                         [inject](int fd, mmsghdr* m, unsigned n) { return (*inject)(fd, m, n); });
  source.start();
  send(classic_struct(0x181, {1}));  // makes the socket readable; the first receive fails
  run_until(io, [&] { return sink.frames.size() == 1; });
  ASSERT_EQ(sink.frames.size(), 1u);
  ASSERT_GE(sink.states.size(), 3u);
  EXPECT_EQ(sink.states[0].first, SourceState::up);
  EXPECT_EQ(sink.states[1].first, SourceState::down);
  EXPECT_EQ(sink.states[1].second, "can0: interface is down");
  EXPECT_EQ(sink.states[2].first, SourceState::up);
}

TEST(SocketCan, KernelStructRoundTrip) {
  CanFrame f;
  f.id = 0x1ABCDEF0;
  f.extended = true;
  f.fd = true;
  f.esi = true;
  f.length = 16;
  for (int i = 0; i < 16; ++i) f.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  std::array<std::uint8_t, kFdFrameSize> buf;
  ASSERT_EQ(frame_to_kernel(f, buf), kFdFrameSize);
  CanFrame back;
  ASSERT_TRUE(frame_from_kernel(buf, back));
  EXPECT_EQ(back.id, f.id);
  EXPECT_TRUE(back.extended && back.fd && back.esi && !back.brs);
  EXPECT_EQ(back.length, 16);
  EXPECT_EQ(back.data[15], 0xAF);
  CanFrame raw_dlc;
  raw_dlc.id = 0x123;
  raw_dlc.length = 8;
  raw_dlc.raw_dlc = 12;
  ASSERT_EQ(frame_to_kernel(raw_dlc, buf), kClassicFrameSize);
  ASSERT_TRUE(
      frame_from_kernel(std::span<const std::uint8_t>(buf.data(), kClassicFrameSize), back));
  EXPECT_EQ(back.raw_dlc, 12);
  EXPECT_FALSE(frame_from_kernel(std::span<const std::uint8_t>(buf.data(), 20), back));
}

TEST(SocketCan, NoCanInTheKernelIsAClearError) {
  // This machine's kernel has no AF_CAN; elsewhere the interface does not exist. Either way the
  // message names the interface and the reason.
  try {
    open_can_socket("nosuchcan0");
    FAIL();
  } catch (const SocketCanError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("nosuchcan0: ", 0), 0u) << what;
    EXPECT_TRUE(what.find("no CAN support") != std::string::npos ||
                what.find("no such CAN interface") != std::string::npos)
        << what;
  }
}

TEST(SocketCan, MissingInterfaceIsWaitedFor) {
  boost::asio::io_context io;
  RecordingSink sink;
  SocketCanOptions o;
  o.interface = "nosuchcan0";
  o.min_backoff = std::chrono::milliseconds(1);
  o.max_backoff = std::chrono::milliseconds(2);
  SocketCanSource source(io, o, sink);
  source.start();
  io.run_for(std::chrono::milliseconds(30));  // several reopen attempts, no crash, no busy loop
  source.stop();
  ASSERT_EQ(sink.states.size(), 1u);  // reported once, not on every retry
  EXPECT_EQ(sink.states[0].first, SourceState::missing);
  EXPECT_EQ(source.state(), SourceState::missing);
}

}  // namespace
}  // namespace toolpose::can

namespace toolpose::can {
namespace {

// A refused option is said, not ignored: on a socket that is no CAN socket (a socketpair) every
// CAN_RAW option fails, and each failure names the option, what it costs, and why.
TEST(SocketCanSource, RefusedSocketOptionsAreReported) {
  int fds[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_DGRAM, 0, fds), 0);
  SocketCanOptions o;
  o.filters = {{0x181, false}};
  const std::vector<std::string> failed = configure_can_socket(fds[0], o);
  ASSERT_GE(failed.size(), 2u);
  EXPECT_EQ(failed[0].rfind("CAN_RAW_FILTER (kernel filters: every frame reaches toolposed): ", 0),
            0u)
      << failed[0];
  EXPECT_EQ(failed[1].rfind("CAN_RAW_ERR_FILTER (no error frames): ", 0), 0u) << failed[1];
  close(fds[0]);
  close(fds[1]);
}

}  // namespace
}  // namespace toolpose::can
