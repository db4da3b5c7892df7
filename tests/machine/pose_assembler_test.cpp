#include "toolpose/machine/pose_assembler.hpp"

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

}  // namespace
}  // namespace toolpose::machine
