#include "toolpose/machine/pose_pipeline.hpp"

#include <cmath>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/count_allocations.hpp"
#include "toolpose/machine/machine_file.hpp"

namespace toolpose::machine {
namespace {

can::CanFrame axis_frame(std::uint32_t id, std::int32_t counts, std::int64_t t) {
  can::CanFrame f;
  f.id = id;
  f.length = 8;
  f.timestamp_ns = t;
  const auto u = static_cast<std::uint32_t>(counts);
  for (int i = 0; i < 4; ++i) f.data[i] = static_cast<std::uint8_t>(u >> (8 * i));
  return f;
}

TEST(PosePipeline, FrameToPoseAllocatesNothing) {
  const MachineSetup setup = load_setup("");
  PosePipeline pipeline(setup, {});
  std::uint64_t poses = 0;
  double last_x = 0;
  auto on_pose = [&](const Pose& p, const LivePoseInfo&) {
    ++poses;
    last_x = p.T_reference_tool.p.x();
  };
  auto cycle = [&](int k) {
    const std::int64_t t = 1'000'000'000 + k * 1'000'000;
    pipeline.on_frame(axis_frame(0x181, 400000 + k, t), on_pose);
    pipeline.on_frame(axis_frame(0x182, 0, t + 100'000), on_pose);
    pipeline.on_frame(axis_frame(0x183, 10 * k, t + 200'000), on_pose);
    pipeline.on_frame(axis_frame(0x700, 5, t + 300'000), on_pose);  // unmapped, e.g. a heartbeat
    can::CanFrame short_y = axis_frame(0x182, 0, t + 400'000);
    short_y.length = 2;  // too short for Y_ActualPosition: a decode error, counted per message
    pipeline.on_frame(short_y, on_pose);
  };
  cycle(0);  // the first pose sizes the pose's vectors
  const long before = test::allocations();
  for (int k = 1; k <= 1000; ++k) cycle(k);
  EXPECT_EQ(test::allocations() - before, 0);
  EXPECT_EQ(poses, 1001u);
  EXPECT_EQ(pipeline.counters().frames, 5005u);
  EXPECT_EQ(pipeline.counters().unmapped, 1001u);
  EXPECT_EQ(pipeline.counters().decode_errors, 1001u);
  for (const auto& e : pipeline.counters().decode_errors_by_message) {
    EXPECT_EQ(e.count, e.message->name == "Y_AXIS" ? 1001u : 0u) << e.message->name;
  }
  EXPECT_GT(last_x, 0);
}

// The same on a CANopen bus: SYNC, PDOs, heartbeats, an EMCY, the drive states copied into each
// pose.
TEST(PosePipeline, TheCanopenPathAllocatesNothing) {
  const MachineSetup setup =
      load_setup(std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/mill-turn-canopen.json");
  PosePipeline pipeline(setup, make_pipeline_options("", 20));
  std::uint64_t poses = 0;
  auto on_pose = [&](const Pose&, const LivePoseInfo& info) {
    poses += info.drives.size() == 3 ? 1 : 0;
  };
  auto cycle = [&](int k) {
    const std::int64_t t = 1'000'000'000 + k * 1'000'000;
    can::CanFrame sync;
    sync.id = 0x080;
    sync.timestamp_ns = t;
    pipeline.on_frame(sync, on_pose);
    pipeline.on_frame(axis_frame(0x181, 400000 + k, t + 100'000), on_pose);
    pipeline.on_frame(axis_frame(0x182, 0, t + 200'000), on_pose);
    pipeline.on_frame(axis_frame(0x183, 10 * k, t + 300'000), on_pose);
    can::CanFrame heartbeat = axis_frame(0x702, 5, t + 400'000);
    heartbeat.length = 1;
    pipeline.on_frame(heartbeat, on_pose);
    pipeline.on_frame(axis_frame(0x081, 0x7305, t + 500'000), on_pose);  // an EMCY of node 1
  };
  cycle(0);
  const long before = test::allocations();
  for (int k = 1; k <= 1000; ++k) cycle(k);
  EXPECT_EQ(test::allocations() - before, 0);
  EXPECT_EQ(poses, 1001u);
  EXPECT_EQ(pipeline.drives()->counters().emcy_frames, 1001u);
}

// The callback-less form (replay --format summary) forms, numbers and counts the same poses and
// computes the last one on request, equal to the last one the callback form delivered.
TEST(PosePipeline, UnsolvedFormCountsTheSamePosesAndComputesTheLastOnRequest) {
  const MachineSetup setup = load_setup("");
  PosePipeline solved(setup, {});
  PosePipeline unsolved(setup, {});
  EXPECT_EQ(unsolved.last_pose(), nullptr);
  std::string last_json;
  auto on_pose = [&](const Pose& p, const LivePoseInfo& info) {
    last_json.clear();
    append_live_pose_json(last_json, *setup.machine, p, info);
  };
  std::vector<can::CanFrame> frames;
  for (int k = 0; k < 300; ++k) {
    const std::int64_t t = 1'000'000'000 + k * 1'000'000;
    frames.push_back(axis_frame(0x181, 400000 + 37 * k, t));
    frames.push_back(axis_frame(0x182, -1000 * k, t + 100'000));
    if (k % 7 != 3) frames.push_back(axis_frame(0x183, 12345 * k, t + 200'000));  // C drops out
    frames.push_back(axis_frame(0x700, 5, t + 300'000));
  }
  for (const auto& f : frames) {
    solved.on_frame(f, on_pose);
    unsolved.on_frame(f);
  }
  solved.finish(on_pose);
  unsolved.finish();
  EXPECT_EQ(unsolved.counters().poses, solved.counters().poses);
  EXPECT_EQ(unsolved.counters().decoded, solved.counters().decoded);
  EXPECT_EQ(unsolved.counters().unmapped, solved.counters().unmapped);
  EXPECT_GT(unsolved.counters().poses, 250u);
  const Pose* last = unsolved.last_pose();
  ASSERT_NE(last, nullptr);
  std::string json;
  append_live_pose_json(json, *setup.machine, *last, unsolved.last_info());
  EXPECT_EQ(json, last_json);
}

// The rates JointRates gives at a pose, as a vector.
std::vector<double> at(JointRates& rates, std::int64_t t, const std::vector<AxisState>& axes) {
  std::vector<double> out(axes.size());
  rates.at_pose(t, axes, out);
  return out;
}

// The default machine's values in file order: C (continuous), X, Y.
std::vector<AxisState> states(double c, double x, double y, std::int64_t t_ns) {
  return {{c, t_ns, 1, false}, {x, t_ns, 1, false}, {y, t_ns, 1, false}};
}

TEST(JointRates, FromTheLastTwoSamplesWithContinuousJointsUnwrapped) {
  JointRates rates(default_machine(), 500);
  const std::int64_t t0 = 1'000'000'000;
  auto r = at(rates, t0, states(179, 10, 0, t0));
  EXPECT_TRUE(std::isnan(r[0]));  // one sample: not known yet
  r = at(rates, t0 + 10'000'000, states(-179, 10.5, 0, t0 + 10'000'000));
  EXPECT_NEAR(r[0], 200, 1e-9);  // 179° → −179° is +2° in 10 ms, not −358°
  EXPECT_NEAR(r[1], 50, 1e-9);
  EXPECT_EQ(r[2], 0);
  // The same samples again (a pose formed on another axis's frame): the rates stay.
  r = at(rates, t0 + 12'000'000, states(-179, 10.5, 0, t0 + 10'000'000));
  EXPECT_NEAR(r[1], 50, 1e-9);
  // No report for more than two intervals: the axis stands (drives that send on change).
  r = at(rates, t0 + 31'000'000, states(-179, 10.5, 0, t0 + 10'000'000));
  EXPECT_EQ(r[1], 0);
  // Stale: unknown.
  r = at(rates, t0 + 600'000'000, states(-179, 10.5, 0, t0 + 10'000'000));
  EXPECT_TRUE(std::isnan(r[1]));
  // A gap longer than the stale time between two samples: unknown, then known again.
  r = at(rates, t0 + 700'000'000, states(-179, 11, 0, t0 + 700'000'000));
  EXPECT_TRUE(std::isnan(r[1]));
  r = at(rates, t0 + 701'000'000, states(-179, 11.1, 0, t0 + 701'000'000));
  EXPECT_NEAR(r[1], 100, 1e-6);
}

TEST(JointRates, RevoluteJointsAreNotUnwrappedAndSamplesWithoutTimeHaveNoRate) {
  const Machine m = load_machine_file(std::string(TOOLPOSE_SOURCE_DIR) +
                                      "/examples/machines/mill-turn-xyzbc.json");
  const int b = *m.find_value("B");
  JointRates rates(m, 500);
  std::vector<AxisState> axes(m.values.size(), AxisState{0, 0, 1, false});
  axes[b] = {100, 0, 1, false};
  at(rates, 0, axes);
  axes[b] = {-100, 10'000'000, 1, false};
  for (auto& a : axes) a.time_ns = 10'000'000;
  EXPECT_NEAR(at(rates, 10'000'000, axes)[b], -20000, 1e-6);  // a limited joint: −200°
  for (auto& a : axes) a.time_ns = can::kNoTimestamp;
  EXPECT_TRUE(std::isnan(at(rates, can::kNoTimestamp, axes)[b]));
}

TEST(PosePipeline, PosesCarryTheVelocityOfTheirJointRates) {
  const MachineSetup setup = load_setup("");
  PosePipeline pipeline(setup, {});
  std::vector<std::optional<PoseVelocity>> v;
  auto on_pose = [&](const Pose& p, const LivePoseInfo&) { v.push_back(p.velocity); };
  for (int k = 0; k < 3; ++k) {
    const std::int64_t t = 1'000'000'000 + k * 1'000'000;
    pipeline.on_frame(axis_frame(0x181, 300000 + 10 * k, t), on_pose);  // X: 1 µm per ms
    pipeline.on_frame(axis_frame(0x182, 0, t + 100'000), on_pose);
    pipeline.on_frame(axis_frame(0x183, 0, t + 200'000), on_pose);
  }
  pipeline.finish(on_pose);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_FALSE(v[0]);
  ASSERT_TRUE(v[2]);
  // X moves at 1 mm/s; C = 0, so relative to the spindle the tool moves along +x.
  EXPECT_NEAR(v[2]->linear_mm_s.x(), 1, 1e-9);
  EXPECT_NEAR(v[2]->feed_mm_min, 60, 1e-7);
}

const std::string kExampleMachines = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/";

TEST(PosePipeline, AVelocitySignalGivesTheRateNotThePositionDifferences) {
  // The 5-axis example: C's speed in rpm (C_SpeedActual, velocity_scale 6 → deg/s).
  const MachineSetup setup = load_setup(kExampleMachines + "mill-turn-5axis.json");
  const AxisDecoder& d = *setup.decoder;
  const int c = *setup.machine->find_value("C");
  ASSERT_NE(d.velocity_bound()[c].message, nullptr);
  EXPECT_EQ(d.velocity_bound()[c].signal->name, "C_SpeedActual");
  EXPECT_EQ(d.velocity_bound()[*setup.machine->find_value("X")].message, nullptr);
  PosePipeline pipeline(setup, {});
  std::vector<std::optional<PoseVelocity>> v;
  auto on_pose = [&](const Pose& p, const LivePoseInfo&) { v.push_back(p.velocity); };
  for (int k = 0; k < 3; ++k) {
    const std::int64_t t = 1'000'000'000 + k * 1'000'000;
    for (std::uint32_t id = 0x181; id <= 0x184; ++id) {
      pipeline.on_frame(axis_frame(id, id == 0x181 ? 400000 : 0, t + (id - 0x181) * 100'000),
                        on_pose);
    }
    // C stands still by its position, but its drive reports 60 rpm: the signal wins.
    can::CanFrame cf = axis_frame(0x185, 0, t + 400'000);
    const std::int32_t speed = 6000;  // 0.01 rpm per count
    for (int i = 0; i < 3; ++i) cf.data[4 + i] = static_cast<std::uint8_t>(speed >> (8 * i));
    pipeline.on_frame(cf, on_pose);
  }
  ASSERT_EQ(v.size(), 3u);  // (the third pose is formed at the end of the input)
  ASSERT_TRUE(v[1]);
  // The spindle frame turns at 360 deg/s under the tool: it turns the other way relative to it.
  EXPECT_NEAR(v[1]->angular_deg_s.z(), -360, 1e-9);
  EXPECT_GT(v[1]->feed_mm_min, 0);
}

TEST(PosePipeline, ACanopenAxisTakesItsNodesVelocityActualValueWhenMapped) {
  const MachineSetup setup = load_setup(kExampleMachines + "mill-turn-canopen.json");
  const AxisDecoder& d = *setup.decoder;
  // Only the C drive's TPDO maps 0x606C: X and Y get their rates from their positions.
  ASSERT_NE(d.velocity_bound()[*setup.machine->find_value("C")].message, nullptr);
  EXPECT_EQ(d.velocity_bound()[*setup.machine->find_value("C")].signal->name, "0x606C");
  EXPECT_EQ(d.velocity_bound()[*setup.machine->find_value("X")].message, nullptr);
}

TEST(PosePipeline, AVelocitySignalInAnotherUnitNeedsItsScale) {
  const std::string path = ::testing::TempDir() + "rpm-without-scale.json";
  std::ofstream(path) << R"({"format": "toolpose-machine/1", "name": "m",
    "reference_frame": "spindle", "tool_frame": "tool", "joints": [
    {"name": "C", "type": "continuous", "parent": "base", "child": "spindle", "axis": [0, 0, 1]},
    {"name": "X", "type": "prismatic", "parent": "base", "child": "tool",
     "limits": {"lower": -10, "upper": 300}}],
    "can": {"dbc": ")" << kExampleMachines
                      << R"(mill-turn-5axis.dbc"},
    "axes": {"X": {"signal": "X_PositionActual"},
             "C": {"signal": "C_PositionActual", "velocity_signal": "C_SpeedActual"}}})";
  try {
    load_setup(path);
    FAIL() << "rpm for a joint in deg must need velocity_scale";
  } catch (const InputFileError& e) {
    EXPECT_STREQ(e.what(), (path + ": axes.C.velocity_signal: signal C_SpeedActual is in rpm, "
                                   "joint C in deg/s: give \"velocity_scale\": 6")
                               .c_str());
  }
}

}  // namespace
}  // namespace toolpose::machine
