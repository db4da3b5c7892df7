#include "toolpose/machine/pose_assembler.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace toolpose::machine {
namespace {

constexpr std::int64_t kMs = 1'000'000;

struct Recorder {
  std::vector<FormedPose> poses;
  std::vector<std::vector<double>> values;
  void operator()(const FormedPose& p) {
    poses.push_back(p);
    std::vector<double> v;
    for (const AxisState& a : p.axes) v.push_back(a.value);
    values.push_back(v);
  }
};

void frame(PoseAssembler& a, Recorder& r, std::int64_t t, int axis, double value) {
  const AxisSample s{axis, value, false};
  a.add_frame(t, std::span<const AxisSample>(&s, 1), r);
}

TEST(PoseAssembler, OnePosePerSyncCycle) {
  PoseAssembler a(3, {});
  Recorder r;
  for (int k = 0; k < 3; ++k) {
    frame(a, r, k * kMs + 0, 0, 10 + k);
    frame(a, r, k * kMs + 100'000, 1, 20 + k);
    frame(a, r, k * kMs + 200'000, 2, 30 + k);
  }
  ASSERT_EQ(r.poses.size(), 3u);
  EXPECT_EQ(r.poses[2].sequence, 3u);
  EXPECT_EQ(r.values[2], (std::vector<double>{12, 22, 32}));
  EXPECT_EQ(r.poses[1].time_ns, 1 * kMs + 200'000);  // the newest sample
  EXPECT_EQ(r.poses[1].skew_ns, 200'000);
}

TEST(PoseAssembler, NoPoseUntilEveryAxisWasSeen) {
  PoseAssembler a(3, {});
  Recorder r;
  frame(a, r, 0, 0, 1);
  frame(a, r, 1, 1, 1);
  frame(a, r, 30 * kMs, 0, 2);  // the cycle times out, but C was never seen
  a.finish(r);
  EXPECT_TRUE(r.poses.empty());
  EXPECT_FALSE(a.all_seen());
}

TEST(PoseAssembler, SilentAxesKeepTheirValueAfterTheTimeout) {
  PoseAssembler a(3, {});
  Recorder r;
  frame(a, r, 0, 0, 1);
  frame(a, r, 0, 1, 2);
  frame(a, r, 0, 2, 3);        // pose 1
  frame(a, r, 1 * kMs, 0, 5);  // only X moves (send on change)
  EXPECT_EQ(r.poses.size(), 1u);
  frame(a, r, 25 * kMs, 2, 7);  // 24 ms after the cycle opened: it is formed first, without C
  ASSERT_EQ(r.poses.size(), 2u);
  EXPECT_EQ(r.values[1], (std::vector<double>{5, 2, 3}));
  EXPECT_EQ(r.poses[1].time_ns, 1 * kMs);
  EXPECT_EQ(r.poses[1].skew_ns, 1 * kMs);
  a.advance_to(60 * kMs, r);  // the open cycle (C = 7) times out on frame time alone
  ASSERT_EQ(r.poses.size(), 3u);
  EXPECT_EQ(r.values[2], (std::vector<double>{5, 2, 7}));
}

TEST(PoseAssembler, ARepeatedAxisStartsTheNextCycle) {
  PoseAssembler a(3, {});
  Recorder r;
  frame(a, r, 0, 0, 1);
  frame(a, r, 0, 1, 1);
  frame(a, r, 0, 2, 1);
  frame(a, r, 1 * kMs, 0, 2);
  frame(a, r, 2 * kMs, 0, 3);  // X again before Y and C: the open cycle (X = 2) is formed
  ASSERT_EQ(r.poses.size(), 2u);
  EXPECT_EQ(r.values[1], (std::vector<double>{2, 1, 1}));
}

TEST(PoseAssembler, OpenCycleIsFormedAtTheEnd) {
  PoseAssembler a(2, {});
  Recorder r;
  frame(a, r, 0, 0, 1);
  frame(a, r, 0, 1, 1);
  frame(a, r, 1 * kMs, 0, 9);
  a.finish(r);
  ASSERT_EQ(r.poses.size(), 2u);
  EXPECT_EQ(r.values[1], (std::vector<double>{9, 1}));
}

TEST(PoseAssembler, FrameModeGivesAPosePerFrame) {
  PoseAssembler a(2, {PoseOn::frame, 20 * kMs});
  Recorder r;
  frame(a, r, 0, 0, 1);
  EXPECT_TRUE(r.poses.empty());
  frame(a, r, 1, 1, 1);
  frame(a, r, 2, 0, 2);
  frame(a, r, 3, 0, 3);
  a.finish(r);
  ASSERT_EQ(r.poses.size(), 3u);
  EXPECT_EQ(r.values[2], (std::vector<double>{3, 1}));
}

TEST(PoseAssembler, OneFrameWithSeveralAxes) {
  PoseAssembler a(2, {});
  Recorder r;
  const AxisSample both[] = {{0, 1, false}, {1, 2, false}};
  a.add_frame(5, both, r);
  ASSERT_EQ(r.poses.size(), 1u);
  EXPECT_EQ(r.poses[0].skew_ns, 0);
}

// Phase lock: a 1 kHz bus whose drives answer in bursts (X, Y, C about 80 µs apart, with jitter),
// captured from the middle of a burst — starting at each axis in turn. From the third pose on,
// no pose mixes two bursts: its skew is at most the spread of one burst, not a cycle period.
TEST(PoseAssemblerPhaseLock, ACaptureStartingMidBurstComesBackInPhase) {
  for (int first_axis = 0; first_axis < 3; ++first_axis) {
    SCOPED_TRACE("capture starts at axis " + std::to_string(first_axis));
    PoseAssembler a(3, {});
    Recorder r;
    std::uint32_t seed = 12345u + static_cast<std::uint32_t>(first_axis);
    auto jitter = [&] {  // ±30 µs, a fixed linear congruential sequence
      seed = seed * 1664525u + 1013904223u;
      return static_cast<std::int64_t>(seed >> 8) % 60'000 - 30'000;
    };
    std::int64_t max_spread = 0;
    for (int k = 0; k < 50; ++k) {
      std::int64_t times[3];
      for (int axis = 0; axis < 3; ++axis)
        times[axis] = k * kMs + 100'000 + axis * 80'000 + jitter();
      max_spread = std::max(max_spread, std::max({times[0], times[1], times[2]}) -
                                            std::min({times[0], times[1], times[2]}));
      for (int axis = 0; axis < 3; ++axis) {
        if (k == 0 && axis < first_axis) continue;  // before the capture started
        frame(a, r, times[axis], axis, k);
      }
    }
    a.finish(r);
    ASSERT_GE(r.poses.size(), 48u);
    for (std::size_t p = 2; p < r.poses.size(); ++p) {
      EXPECT_LE(r.poses[p].skew_ns, max_spread) << "pose " << p;
      // One burst: every axis carries the same cycle number.
      EXPECT_EQ(r.values[p][0], r.values[p][2]) << "pose " << p;
    }
    EXPECT_GT(a.learnt_period_ns(), 900'000);
    EXPECT_LT(a.learnt_period_ns(), 1'100'000);
  }
}

// Without a gap between bursts (the drives spread over the whole period) there is nothing to lock
// to: the usual rules apply, and a frame every third of a period never closes a cycle early.
TEST(PoseAssemblerPhaseLock, EvenlySpreadFramesAreFormedByTheUsualRules) {
  PoseAssembler a(3, {});
  Recorder r;
  for (int k = 0; k < 10; ++k) {
    for (int axis = 0; axis < 3; ++axis) frame(a, r, k * 3'000'000 + axis * 1'000'000, axis, k);
  }
  ASSERT_EQ(r.poses.size(), 10u);
  for (const auto& v : r.values) EXPECT_EQ(v[0], v[2]);
}

// Two drives half a period apart, each frame delayed by up to half the silence (a quarter of the
// period), order kept: the phases leave two gaps of about the same width, never one silence, so
// the bus is never locked and every pose pairs the two drives of one cycle, as sent.
TEST(PoseAssemblerPhaseLock, TwoDrivesHalfAPeriodApartWithJitterAreNeverLocked) {
  PoseAssembler a(2, {});
  Recorder r;
  std::uint32_t seed = 777u;
  std::int64_t previous = 0;
  for (int k = 0; k < 5000; ++k) {
    for (int axis = 0; axis < 2; ++axis) {
      seed = seed * 1664525u + 1013904223u;
      const std::int64_t delay = static_cast<std::int64_t>(seed >> 8) % 250'001;
      previous = std::max(previous, k * kMs + axis * 500'000 + delay);
      frame(a, r, previous, axis, k);
      ASSERT_FALSE(a.phase_locked()) << "cycle " << k;
    }
  }
  ASSERT_EQ(r.poses.size(), 5000u);
  for (const auto& v : r.values) ASSERT_EQ(v[0], v[1]);
}

// A bus that halves its rate while locked (the SYNC period goes from 1 ms to 2 ms): the lock is
// given up, the new period learnt and locked to, and the poses are one per burst again.
TEST(PoseAssemblerPhaseLock, ABusThatChangesItsRateIsLockedAgainAtTheNewOne) {
  PoseAssembler a(3, {});
  Recorder r;
  std::int64_t t0 = 0;
  int cycle = 0;
  for (const std::int64_t period : {kMs, 2 * kMs}) {
    for (int k = 0; k < 200; ++k, ++cycle) {
      for (int axis = 0; axis < 3; ++axis)
        frame(a, r, t0 + k * period + axis * 60'000, axis, cycle);
    }
    t0 += 200 * period;
  }
  a.finish(r);
  EXPECT_TRUE(a.phase_locked());
  EXPECT_NEAR(static_cast<double>(a.learnt_period_ns()), 2.0 * kMs, 2000);  // within 0.1 %
  EXPECT_EQ(r.poses.size(), 400u);
  for (const auto& v : r.values) EXPECT_EQ(v[0], v[2]);
}

void sync(PoseAssembler& a, Recorder& r, std::int64_t t) {
  a.sync(t, r);
}

AssemblerOptions on_sync() {
  AssemblerOptions o;
  o.pose_on = PoseOn::sync;
  return o;
}

TEST(PoseAssemblerSync, AFullPeriodIsAPoseAtTheSyncTimeWithoutSkew) {
  PoseAssembler a(3, on_sync());
  Recorder r;
  for (int k = 0; k < 3; ++k) {
    sync(a, r, k * kMs);
    for (int axis = 0; axis < 3; ++axis) frame(a, r, k * kMs + 100'000 * (axis + 1), axis, k);
  }
  ASSERT_EQ(r.poses.size(), 3u);  // each formed as soon as its last axis arrived
  EXPECT_EQ(r.poses[2].time_ns, 2 * kMs);
  EXPECT_EQ(r.poses[2].skew_ns, 0);
  EXPECT_EQ(r.poses[2].axes[1].time_ns, 2 * kMs);
  EXPECT_EQ(a.sync_counts().syncs, 3u);
  EXPECT_EQ(a.sync_counts().periods, 3u);
  EXPECT_EQ(a.sync_counts().incomplete, 0u);
}

TEST(PoseAssemblerSync, AMissingPdoFormsThePeriodAtTheNextSync) {
  PoseAssembler a(3, on_sync());
  Recorder r;
  sync(a, r, 0);
  for (int axis = 0; axis < 3; ++axis) frame(a, r, 100'000 * (axis + 1), axis, 1);
  sync(a, r, 1 * kMs);
  frame(a, r, 1 * kMs + 100'000, 0, 2);
  frame(a, r, 1 * kMs + 300'000, 2, 2);  // Y's PDO of period 2 is lost
  EXPECT_EQ(r.poses.size(), 1u);
  sync(a, r, 2 * kMs);
  ASSERT_EQ(r.poses.size(), 2u);
  EXPECT_EQ(r.poses[1].time_ns, 1 * kMs);
  EXPECT_EQ(r.values[1], (std::vector<double>{2, 1, 2}));  // Y keeps its last value
  EXPECT_EQ(r.poses[1].skew_ns, 1 * kMs);                  // Y's value is a period older
  EXPECT_EQ(a.sync_counts().incomplete, 1u);
}

TEST(PoseAssemblerSync, ALatePdoCountsForThePeriodItArrivesIn) {
  PoseAssembler a(2, on_sync());
  Recorder r;
  sync(a, r, 0);
  frame(a, r, 100'000, 0, 1);
  frame(a, r, 200'000, 1, 1);
  sync(a, r, 1 * kMs);
  frame(a, r, 1 * kMs + 100'000, 0, 2);
  sync(a, r, 2 * kMs);                   // Y of period 2 is late ...
  frame(a, r, 2 * kMs + 10'000, 1, 2);   // ... and arrives after SYNC 3: period 3's value
  frame(a, r, 2 * kMs + 100'000, 0, 3);  // period 3 complete
  frame(a, r, 2 * kMs + 200'000, 1, 3);  // Y's own period-3 value: newest wins, no new pose
  ASSERT_EQ(r.poses.size(), 3u);
  EXPECT_EQ(r.values[1], (std::vector<double>{2, 1}));
  EXPECT_EQ(r.values[2], (std::vector<double>{3, 2}));
  EXPECT_EQ(a.axes()[1].value, 3);
  EXPECT_EQ(a.sync_counts().incomplete, 1u);
  EXPECT_EQ(a.sync_counts().periods, 3u);
}

TEST(PoseAssemblerSync, APeriodWithoutReportsFormsNoPose) {
  PoseAssembler a(1, on_sync());
  Recorder r;
  sync(a, r, 0);
  frame(a, r, 100'000, 0, 1);
  sync(a, r, 1 * kMs);  // the drive is stopped: nothing in periods 2 and 3
  sync(a, r, 2 * kMs);
  sync(a, r, 3 * kMs);
  frame(a, r, 3 * kMs + 100'000, 0, 2);
  a.finish(r);
  ASSERT_EQ(r.poses.size(), 2u);
  EXPECT_EQ(a.sync_counts().incomplete, 2u);
}

TEST(PoseAssemblerSync, BeforeTheFirstSyncPosesAreFormedPerCycle) {
  PoseAssembler a(2, on_sync());
  Recorder r;
  frame(a, r, 0, 0, 1);
  frame(a, r, 100'000, 1, 1);  // a cycle: pose 1
  frame(a, r, 1 * kMs, 0, 2);
  sync(a, r, 1 * kMs + 500'000);  // forms the open cycle, then periods rule
  ASSERT_EQ(r.poses.size(), 2u);
  frame(a, r, 1 * kMs + 600'000, 0, 3);
  EXPECT_FALSE(a.cycle_deadline_ns());  // no cycle timeout once SYNC is seen
  a.advance_to(100 * kMs, r);
  EXPECT_EQ(r.poses.size(), 2u);
  a.finish(r);  // the open period, incomplete
  ASSERT_EQ(r.poses.size(), 3u);
  EXPECT_EQ(r.poses[2].time_ns, 1 * kMs + 500'000);
}

TEST(PoseAssemblerSync, SyncIsIgnoredInOtherModes) {
  PoseAssembler a(1, {});
  Recorder r;
  sync(a, r, 0);
  EXPECT_EQ(a.sync_counts().syncs, 0u);
}
// The first frames held (docs/interface.md, "The first frames are held").
AssemblerOptions holding() {
  AssemblerOptions o;
  o.hold_first_frames = true;
  return o;
}

// Three drives in bursts 1 ms apart, with a little jitter: `bursts` of them from `t0`.
void bursts(PoseAssembler& a, Recorder& r, int from, int to, std::int64_t t0 = 0) {
  for (int k = from; k < to; ++k) {
    for (int axis = 0; axis < 3; ++axis) {
      frame(a, r, t0 + k * kMs + axis * 50'000 + (k * 7 + axis * 3) % 11 * 1000, axis,
            100 * axis + k);
    }
  }
}

TEST(PoseAssemblerHold, HeldPosesAreThoseFormedAtOnceOnlyLater) {
  PoseAssembler now(3, {});
  PoseAssembler held(3, holding());
  Recorder r_now, r_held;
  bursts(now, r_now, 0, 5);
  bursts(held, r_held, 0, 5);
  EXPECT_EQ(r_now.poses.size(), 5u);
  EXPECT_TRUE(r_held.poses.empty());  // nine reports of an axis and 32 frames not yet seen
  EXPECT_TRUE(held.holding());
  EXPECT_TRUE(held.seen(2));  // held frames count as heard
  ASSERT_TRUE(held.cycle_deadline_ns().has_value());
  EXPECT_EQ(*held.cycle_deadline_ns(), PoseAssembler::kHoldNs);  // from the first held frame
  bursts(now, r_now, 5, 40);
  bursts(held, r_held, 5, 40);
  EXPECT_FALSE(held.holding());
  ASSERT_EQ(r_held.poses.size(), r_now.poses.size());
  for (std::size_t k = 0; k < r_now.poses.size(); ++k) {
    EXPECT_EQ(r_held.poses[k].sequence, r_now.poses[k].sequence);
    EXPECT_EQ(r_held.poses[k].time_ns, r_now.poses[k].time_ns);
    EXPECT_EQ(r_held.values[k], r_now.values[k]) << "pose " << k;
  }
  EXPECT_TRUE(held.phase_locked());
  EXPECT_NEAR(static_cast<double>(held.learnt_period_ns()), 1e6, 1e4);
}

TEST(PoseAssemblerHold, ASlowBusIsHeldNoLongerThanTheBound) {
  PoseAssembler a(2, holding());
  Recorder r;
  // 50 ms apart: the hold ends with frame time, at the first frame or clock tick past 64 ms.
  frame(a, r, 0, 0, 1);
  frame(a, r, 1 * kMs, 1, 2);
  frame(a, r, 50 * kMs, 0, 3);
  frame(a, r, 51 * kMs, 1, 4);
  EXPECT_TRUE(r.poses.empty());
  a.advance_to(63 * kMs, r);
  EXPECT_TRUE(r.poses.empty());
  a.advance_to(64 * kMs, r);
  EXPECT_FALSE(a.holding());
  ASSERT_EQ(r.poses.size(), 2u);  // both cycles were complete
  EXPECT_EQ(r.values[0], (std::vector<double>{1, 2}));
  EXPECT_EQ(r.values[1], (std::vector<double>{3, 4}));
  frame(a, r, 100 * kMs, 0, 5);  // formed with the frame that closes it from now on
  frame(a, r, 101 * kMs, 1, 6);
  ASSERT_EQ(r.poses.size(), 3u);
  EXPECT_EQ(r.values[2], (std::vector<double>{5, 6}));
}

TEST(PoseAssemblerHold, AFrameWithoutTimeEndsTheHold) {
  PoseAssembler a(2, holding());
  Recorder r;
  frame(a, r, 0, 0, 1);
  frame(a, r, 100'000, 1, 2);
  EXPECT_TRUE(r.poses.empty());
  frame(a, r, can::kNoTimestamp, 0, 3);
  EXPECT_FALSE(a.holding());
  ASSERT_EQ(r.poses.size(), 1u);
  EXPECT_EQ(r.values[0], (std::vector<double>{1, 2}));
}

TEST(PoseAssemblerHold, EndHoldFormsTheHeldPosesButNotTheOpenCycle) {
  PoseAssembler a(2, holding());
  Recorder r;
  frame(a, r, 0, 0, 1);
  frame(a, r, 100'000, 1, 2);
  frame(a, r, kMs, 0, 3);
  a.end_hold(r);
  ASSERT_EQ(r.poses.size(), 1u);
  EXPECT_EQ(r.values[0], (std::vector<double>{1, 2}));
  a.finish(r);  // the open cycle, at the end of the input
  ASSERT_EQ(r.poses.size(), 2u);
  EXPECT_EQ(r.values[1], (std::vector<double>{3, 2}));
}

TEST(PoseAssemblerHold, OnlyCycleModeHolds) {
  AssemblerOptions o = holding();
  o.pose_on = PoseOn::frame;
  PoseAssembler a(1, o);
  Recorder r;
  frame(a, r, 0, 0, 1);
  EXPECT_FALSE(a.holding());
  EXPECT_EQ(r.poses.size(), 1u);
}

}  // namespace
}  // namespace toolpose::machine
