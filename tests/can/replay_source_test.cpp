#include "toolpose/can/replay_source.hpp"

#include <cstdio>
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
  // Each frame when it is due, plus the 1 ms batching window (a frame is never early).
  EXPECT_EQ(sink.delivered_at[0], 1'000);
  EXPECT_EQ(sink.delivered_at[1], 1'000 + 10'000'000 + 1'000'000);
  EXPECT_EQ(sink.delivered_at[2], 1'000 + 40'000'000 + 1'000'000);
  EXPECT_EQ(sink.delivered_at[3], 1'000 + 40'000'000 + 2'000'000'000 + 1'000'000);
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
  EXPECT_EQ(sink.delivered_at[3], 1'000 + 30'040'000'000 / 2 + 500'000);  // 1 ms recorded
  FakeClock fast_clock;
  Sink fast;
  fast.clock = &fast_clock;
  o.rate = 0;
  ReplaySource(write_log("fast.log"), o, fast_clock).run(fast, std::atomic<bool>{false});
  EXPECT_TRUE(fast_clock.waits.empty());
  EXPECT_EQ(fast.stamps.size(), 4u);
}

TEST(ReplaySource, AtRealTimeOneWakeUpAMillisecondHandsOverEveryFrameDueByThen) {
  // 8000 frames a second for 50 ms: a frame every 125 µs.
  const std::string path = ::testing::TempDir() + "dense.log";
  {
    std::ofstream out(path);
    for (int i = 0; i < 400; ++i) {
      char line[64];
      std::snprintf(line, sizeof line, "(100.%06d) can0 %03X#00\n", i * 125, 0x181 + i % 3);
      out << line;
    }
  }
  FakeClock clock;
  struct Batches : Sink {
    std::size_t calls = 0;
    void on_frames(std::span<const CanFrame> f) override {
      ++calls;
      Sink::on_frames(f);
    }
  } sink;
  sink.clock = &clock;
  ReplayOptions o;
  o.rate = 1;
  ReplaySource(path, o, clock).run(sink, std::atomic<bool>{false});
  ASSERT_EQ(sink.stamps.size(), 400u);
  EXPECT_LE(clock.waits.size(), 51u);  // not 399
  EXPECT_LE(sink.calls, 51u);
  for (std::size_t i = 0; i < 400; ++i) {
    const std::int64_t due = 1'000 + static_cast<std::int64_t>(i) * 125'000;
    EXPECT_GE(sink.delivered_at[i], due) << i;
    EXPECT_LE(sink.delivered_at[i], due + 1'000'000) << i;
  }
}

// Plays `path` looped as fast as possible until `frames` frames came: their times and first bytes.
struct Looped {
  std::vector<std::int64_t> stamps;
  std::vector<int> values;
  std::uint64_t passes;
};
Looped play_looped(const std::string& path, std::size_t frames) {
  FakeClock clock;
  struct StopAfter : Sink {
    std::atomic<bool>* stop = nullptr;
    std::size_t frames = 0;
    std::vector<int> values;
    void on_frames(std::span<const CanFrame> f) override {
      Sink::on_frames(f);
      for (const CanFrame& x : f) values.push_back(x.data[0]);
      if (stamps.size() >= frames) stop->store(true);
    }
  } sink;
  sink.clock = &clock;
  std::atomic<bool> stop{false};
  sink.stop = &stop;
  sink.frames = frames;
  ReplayOptions o;
  o.rate = 0;
  o.loop = true;
  o.batch = 1;
  ReplaySource src(path, o, clock);
  src.run(sink, stop);
  return {sink.stamps, sink.values, src.passes()};
}

std::string write_text(const char* name, const char* text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(ReplaySource, LoopingKeepsTimeIncreasing) {
  const Looped l = play_looped(write_log("loop.log"), 10);
  ASSERT_GE(l.stamps.size(), 10u);
  for (std::size_t i = 1; i < l.stamps.size(); ++i) EXPECT_GT(l.stamps[i], l.stamps[i - 1]);
  // The first id repeats after 30.04 s, the period; pass 2 starts one period after the last
  // burst (182, 183, 181 from 100.01 s): at 130.05 s.
  EXPECT_EQ(l.stamps[4], 130'040'000'000 + 10'000'000);
  EXPECT_GE(l.passes, 2u);
}

// A capture without times (`candump can0`) is stamped from the wall clock as it is handed over:
// the sink is told, so that it does not scale that clock by the replay's rate.
TEST(ReplaySource, UntimedFramesAreStampedFromTheWallClockAndSaySo) {
  struct ClockSink : Sink {
    std::vector<std::string> clocks;
    void on_clock(std::string_view c, std::uint64_t, std::uint64_t) override {
      clocks.emplace_back(c);
    }
  } sink;
  FakeClock clock;
  sink.clock = &clock;
  ReplayOptions o;
  o.rate = 4;
  ReplaySource src(write_text("untimed.log", "  can0  181   [1]  01\n  can0  182   [1]  02\n"), o,
                   clock);
  std::atomic<bool> stop{false};
  src.run(sink, stop);
  ASSERT_EQ(sink.stamps.size(), 2u);
  EXPECT_GT(sink.stamps[0], 1'600'000'000'000'000'000);  // the wall clock's time
  EXPECT_EQ(sink.clocks, std::vector<std::string>{"software"});
  // Timed recordings say nothing: their times are the recording's.
  ClockSink timed;
  timed.clock = &clock;
  ReplaySource(write_log("timed.log"), o, clock).run(timed, stop);
  EXPECT_TRUE(timed.clocks.empty());
}

// A closed program ends where it starts (sim's programs do): looped, its last burst is the next
// pass's first, so the next pass plays on from its second burst, one period later — the wrap
// repeats no pose. Another recording plays again whole, its first burst one period after its
// last.
TEST(ReplaySource, LoopsOnePeriodOnWithoutRepeatingAClosedProgramsEnd) {
  const Looped closed = play_looped(write_text("closed.log",
                                               "(1.000000) can0 181#00\n(1.000100) can0 182#00\n"
                                               "(1.005000) can0 181#01\n(1.005100) can0 182#01\n"
                                               "(1.010000) can0 181#00\n(1.010100) can0 182#00\n"),
                                    14);
  ASSERT_GE(closed.stamps.size(), 14u);
  for (std::size_t i = 0; i < 14; ++i) {
    const auto burst = static_cast<std::int64_t>(i / 2);
    EXPECT_EQ(closed.stamps[i],
              1'000'000'000 + burst * 5'000'000 + static_cast<std::int64_t>(i % 2) * 100'000)
        << i;
    EXPECT_EQ(closed.values[i], burst % 2) << i;  // 0, 1, 0, 1, ...: no burst twice in a row
  }
  const Looped open = play_looped(write_text("open.log",
                                             "(1.000000) can0 181#00\n(1.000100) can0 182#00\n"
                                             "(1.005000) can0 181#01\n(1.005100) can0 182#01\n"),
                                  8);
  ASSERT_GE(open.stamps.size(), 8u);
  EXPECT_EQ(open.stamps[4], 1'010'000'000);  // one period after the last burst
  EXPECT_EQ(open.stamps[5], 1'010'100'000);
  EXPECT_EQ(open.values[4], 0);
}

}  // namespace
}  // namespace toolpose::can
