#include "toolpose/can/replay_source.hpp"

#include <fstream>
#include <vector>

#include <gtest/gtest.h>

namespace toolpose::can {
namespace {

// A clock that jumps instead of sleeping, recording how long it was asked to wait.
struct FakeClock : Clock {
  std::int64_t now = 1'000;
  std::vector<std::int64_t> waits;
  std::int64_t now_ns() override { return now; }
  void sleep_until(std::int64_t t) override {
    waits.push_back(t - now);
    now = std::max(now, t);
  }
};

struct Sink : FrameSink {
  FakeClock* clock = nullptr;
  std::vector<std::int64_t> stamps;
  std::vector<std::int64_t> delivered_at;
  std::vector<SourceState> states;
  std::vector<std::uint64_t> malformed;
  void on_frames(std::span<const CanFrame> f) override {
    for (const CanFrame& x : f) {
      stamps.push_back(x.timestamp_ns);
      delivered_at.push_back(clock->now);
    }
  }
  void on_state(SourceState s, std::string_view) override { states.push_back(s); }
  void on_malformed(std::uint64_t line, std::string_view) override { malformed.push_back(line); }
};

std::string write_log(const char* name) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << "(100.000000) can0 181#00\n"
                         "(100.010000) can0 182#00\n"
                         "(100.030000) can0 12#00\n"  // malformed: reported, skipped
                         "(100.040000) can0 183#00\n"
                         "(130.040000) can0 181#01\n";  // a 30 s gap
  return path;
}

TEST(ReplaySource, RealTimePacingFollowsTheRecordedTimes) {
  FakeClock clock;
  Sink sink;
  sink.clock = &clock;
  ReplayOptions o;
  o.rate = 1;
  o.max_gap_ns = 2'000'000'000;  // the 30 s gap plays as 2 s
  ReplaySource src(write_log("paced.log"), o, clock);
  std::atomic<bool> stop{false};
  src.run(sink, stop);
  ASSERT_EQ(sink.stamps.size(), 4u);
  EXPECT_EQ(sink.delivered_at[0], 1'000);
  EXPECT_EQ(sink.delivered_at[1], 1'000 + 10'000'000);
  EXPECT_EQ(sink.delivered_at[2], 1'000 + 40'000'000);
  EXPECT_EQ(sink.delivered_at[3], 1'000 + 40'000'000 + 2'000'000'000);
  EXPECT_EQ(sink.stamps[3], 130'040'000'000);  // recorded times are kept
  EXPECT_EQ(sink.malformed, std::vector<std::uint64_t>{3});
  EXPECT_EQ(sink.states.back(), SourceState::finished);
}

TEST(ReplaySource, RateFactorAndAsFastAsPossible) {
  FakeClock clock;
  Sink sink;
  sink.clock = &clock;
  ReplayOptions o;
  o.rate = 2;
  o.max_gap_ns = 0;
  ReplaySource(write_log("rate.log"), o, clock).run(sink, std::atomic<bool>{false});
  EXPECT_EQ(sink.delivered_at[3], 1'000 + 30'040'000'000 / 2);
  FakeClock fast_clock;
  Sink fast;
  fast.clock = &fast_clock;
  o.rate = 0;
  ReplaySource(write_log("fast.log"), o, fast_clock).run(fast, std::atomic<bool>{false});
  EXPECT_TRUE(fast_clock.waits.empty());
  EXPECT_EQ(fast.stamps.size(), 4u);
}

TEST(ReplaySource, LoopingKeepsTimeIncreasing) {
  FakeClock clock;
  struct StopAfter : Sink {
    std::atomic<bool>* stop;
    void on_frames(std::span<const CanFrame> f) override {
      Sink::on_frames(f);
      if (stamps.size() >= 10) stop->store(true);
    }
  } sink;
  sink.clock = &clock;
  std::atomic<bool> stop{false};
  sink.stop = &stop;
  ReplayOptions o;
  o.rate = 0;
  o.loop = true;
  o.batch = 1;
  ReplaySource src(write_log("loop.log"), o, clock);
  src.run(sink, stop);
  ASSERT_GE(sink.stamps.size(), 10u);
  for (std::size_t i = 1; i < sink.stamps.size(); ++i)
    EXPECT_GT(sink.stamps[i], sink.stamps[i - 1]);
  // Pass 2 starts one first-gap (10 ms) after pass 1 ended.
  EXPECT_EQ(sink.stamps[4], 130'040'000'000 + 10'000'000);
  EXPECT_GE(src.passes(), 2u);
}

}  // namespace
}  // namespace toolpose::can
