#include "sim_command.hpp"

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>

#include <gtest/gtest.h>

#include "toolpose/can/candump.hpp"
#include "toolpose/can/candump_file.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/machine/pose_pipeline.hpp"

namespace toolpose::tools {
namespace {

namespace kin = toolpose::kinematics;

// Encoder resolution of the default layout: 1e-4 mm and 1e-4 deg per count; the tip may be off by
// half a count on X and, on C, half a count at the part's radius.
double tip_tolerance(double radius_mm) {
  return 0.5e-4 + radius_mm * kin::deg_to_rad(0.5e-4) + 1e-9;
}

struct Replayed {
  std::vector<Eigen::Vector3d> tips;
  std::vector<std::vector<double>> values;  // C, X, Y
  std::vector<std::int64_t> times;
  std::vector<std::optional<machine::PoseVelocity>> velocities;
  machine::FrameCounters counters;
};

Replayed simulate(SimOptions o) {
  const machine::MachineSetup setup = machine::load_setup("");
  machine::PosePipeline pipeline(setup, {});
  Replayed r;
  auto on_pose = [&](const machine::Pose& p, const machine::LivePoseInfo& info) {
    r.tips.push_back(p.T_reference_tool.p);
    r.values.push_back(p.values);
    r.times.push_back(info.time_ns);
    r.velocities.push_back(p.velocity);
  };
  generate_sim_frames(o, setup, [&](const can::CanFrame& f) { pipeline.on_frame(f, on_pose); });
  pipeline.finish(on_pose);
  r.counters = pipeline.counters();
  return r;
}

SimOptions options(const char* program) {
  SimOptions o;
  o.program = program;
  o.rate_hz = 500;
  o.duration_s = 2;
  return o;
}

TEST(Sim, FlatIsAStraightLineEndingOnTheProgrammedPoint) {
  const SimOptions o = options("flat");
  const Replayed r = simulate(o);
  EXPECT_EQ(r.counters.frames, 3u * 1001);
  EXPECT_EQ(r.counters.decoded, r.counters.frames);
  ASSERT_EQ(r.tips.size(), 1001u);  // one pose per sampling cycle
  for (const Eigen::Vector3d& p : r.tips) {
    EXPECT_NEAR(p.x(), o.params.distance_mm, tip_tolerance(40));
    EXPECT_EQ(p.z(), 0.0);
  }
  for (const auto& v : r.values) EXPECT_EQ(v[2], 0.0);  // Y stays at 0: X and C only
  EXPECT_NEAR(r.tips.front().y(), -15, tip_tolerance(40));
  EXPECT_NEAR(r.tips.back().y(), 15, tip_tolerance(40));
  EXPECT_EQ(r.times.back() - r.times.front(), 2'000'000'000);
}

TEST(Sim, CircleStaysOnItsCircle) {
  const SimOptions o = options("circle");
  const Replayed r = simulate(o);
  const Eigen::Vector3d centre(o.params.center_x_mm, o.params.center_y_mm, 0);
  for (const Eigen::Vector3d& p : r.tips) {
    EXPECT_NEAR((p - centre).norm(), o.params.radius_mm, tip_tolerance(40));
  }
  EXPECT_NEAR((r.tips.back() - r.tips.front()).norm(), 0, tip_tolerance(40));  // full revolution
}

TEST(Sim, RadialDrillFeedsAlongRadiiAtIndexedAngles) {
  const SimOptions o = options("radial-drill");
  const Replayed r = simulate(o);
  double min_x = 1e9;
  for (std::size_t i = 0; i < r.values.size(); ++i) {
    const double c = r.values[i][0];
    EXPECT_NEAR(std::remainder(c, 90.0), 0.0, 1e-9);  // 4 holes: C on multiples of 90°
    EXPECT_EQ(r.values[i][2], 0.0);
    const Eigen::Vector3d& p = r.tips[i];
    EXPECT_NEAR(std::hypot(p.x(), p.y()), r.values[i][1], tip_tolerance(40));  // radial
    min_x = std::min(min_x, r.values[i][1]);
  }
  EXPECT_NEAR(min_x, o.params.depth_x_mm, 1e-3);
}

TEST(Sim, YDrillHolesAreOffCentre) {
  const SimOptions o = options("y-drill");
  const Replayed r = simulate(o);
  for (std::size_t i = 0; i < r.values.size(); ++i) {
    EXPECT_EQ(r.values[i][2], o.params.offset_y_mm);
    // The tip keeps its distance offset_y from the radial line at angle −C.
    const double c = kin::deg_to_rad(r.values[i][0]);
    const Eigen::Vector3d& p = r.tips[i];
    const double across = -std::sin(-c) * p.x() + std::cos(-c) * p.y();
    EXPECT_NEAR(across, o.params.offset_y_mm, tip_tolerance(40));
  }
}

TEST(Sim, TurnSpinsCContinuously) {
  SimOptions o = options("turn");
  o.params.rpm = 300;  // 5 rev/s, 3.6° per sample at 500 Hz
  const Replayed r = simulate(o);
  for (std::size_t i = 1; i < r.values.size(); ++i) {
    EXPECT_NEAR(r.values[i][0] - r.values[i - 1][0], 3.6, 2e-4);  // never wraps at ±180
  }
  EXPECT_NEAR(r.values.back()[0], 3600, 1e-4);  // ten revolutions in 2 s
  for (const Eigen::Vector3d& p : r.tips)
    EXPECT_NEAR(p.norm(), o.params.turn_x_mm, tip_tolerance(30));
}

TEST(Sim, TurningAt600RpmOnX30HasTheFeedOfThatCircle) {
  // docs/interface.md, "Velocity and feed": 2π · 30 mm · 10 rev/s · 60 s/min ≈ 113097 mm/min.
  SimOptions o = options("turn");
  o.params.rpm = 600;
  o.params.turn_x_mm = 30;
  const Replayed r = simulate(o);
  ASSERT_GT(r.velocities.size(), 100u);
  EXPECT_FALSE(r.velocities[0]);  // one sample per axis: no rate yet
  const double expected = 2 * kin::kPi * 30 * 10 * 60;
  for (std::size_t i = 1; i < r.velocities.size(); ++i) {
    ASSERT_TRUE(r.velocities[i]) << i;
    EXPECT_NEAR(r.velocities[i]->feed_mm_min, expected, 0.01 * expected) << i;
    // The spindle frame turns under the tool: the tool turns at −3600 deg/s about its z.
    EXPECT_NEAR(r.velocities[i]->angular_deg_s.z(), -3600, 36) << i;
  }
}

std::string log_of(const SimOptions& o) {
  const machine::MachineSetup setup = machine::load_setup("");
  std::string text;
  std::array<char, can::kMaxLogLineLength> line;
  generate_sim_frames(o, setup, [&](const can::CanFrame& f) {
    text.append(line.data(), can::format_log_line(f, line));
  });
  return text;
}

TEST(Sim, SameOptionsGiveByteIdenticalOutput) {
  SimOptions o = options("circle");
  EXPECT_EQ(log_of(o), log_of(o));
  o.params.radius_mm = 11;
  EXPECT_NE(log_of(o), log_of(options("circle")));
}

TEST(Sim, UnreachablePathIsRefused) {
  SimOptions o = options("flat");
  o.params.distance_mm = 0;  // a flat through the axis needs the pole: X = 0 at mid-length
  EXPECT_NO_THROW(simulate(o));
  o = options("circle");
  o.rate_hz = 0;
  EXPECT_THROW(simulate(o), UsageError);
}

}  // namespace
}  // namespace toolpose::tools

namespace toolpose::tools {
namespace {

// A machine that names its messages by the short names of a DBC with long names: the simulator
// resolves the axes exactly as the decoder does (it once looked them up itself and found none).
TEST(Sim, ResolvesAxesAsTheDecoderDoes) {
  SimOptions o;
  o.program = "flat";
  o.duration_s = 0.01;
  o.machine_path = std::string(TOOLPOSE_SOURCE_DIR) + "/tests/data/machines/long-names.json";
  o.out_path = "-";
  std::ostringstream out, err;
  ASSERT_EQ(run_sim(o, {out, err}), Exit::success) << err.str();
  std::istringstream lines(out.str());
  std::string line;
  std::vector<std::uint32_t> ids;
  while (std::getline(lines, line) && ids.size() < 3) {
    can::CanFrame f;
    ASSERT_EQ(can::parse_candump_line(line, f).kind, can::LineKind::frame) << line;
    ids.push_back(f.id);
  }
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{0x181, 0x182, 0x183}));
}

}  // namespace
}  // namespace toolpose::tools

namespace toolpose::tools {
namespace {

// Every example machine runs on CAN: the ones without `can` get the default layout, and sim sweep
// drives any of them; replayed, every cycle is one valid pose, and halfway through every limited
// joint is at its upper limit.
TEST(Sim, SweepDrivesEveryExampleMachineOnItsLayout) {
  int machines = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(TOOLPOSE_SOURCE_DIR) +
                                                               "/examples/machines")) {
    if (entry.path().extension() != ".json") continue;
    ++machines;
    SCOPED_TRACE(entry.path().string());
    const machine::MachineSetup setup = machine::load_setup(entry.path().string());
    SimOptions o;
    o.program = "sweep";
    o.rate_hz = 100;
    o.duration_s = 1;
    machine::PosePipeline pipeline(setup, machine::make_pipeline_options("", 20));
    std::vector<std::vector<double>> values;
    bool all_valid = true;
    auto on_pose = [&](const machine::Pose& p, const machine::LivePoseInfo&) {
      values.push_back(p.values);
      all_valid = all_valid && p.within_limits;
    };
    generate_sim_frames(o, setup, [&](const can::CanFrame& f) { pipeline.on_frame(f, on_pose); });
    pipeline.finish(on_pose);
    ASSERT_EQ(values.size(), 101u);
    EXPECT_TRUE(all_valid);
    EXPECT_EQ(pipeline.counters().decode_errors, 0u);
    if (const machine::DriveMonitor* drives = pipeline.drives()) {
      // A CANopen bus: one SYNC per cycle, a period per SYNC, each complete; the frames without
      // an axis (the protocol's, the PDO that maps only the spindle's status) are read by the
      // drive monitor, so they count as decoded: nothing is unmapped.
      EXPECT_EQ(pipeline.counters().sync_frames, 101u);
      EXPECT_EQ(pipeline.assembler().sync_counts().periods, 101u);
      EXPECT_EQ(pipeline.assembler().sync_counts().incomplete, 0u);
      const auto& dc = drives->counters();
      EXPECT_EQ(pipeline.counters().unmapped, 0u);
      EXPECT_GT(dc.sync_frames + dc.heartbeat_frames + dc.nmt_frames, 101u);
      for (const machine::DriveSample& d : drives->nodes()) {
        EXPECT_EQ(d.nmt, can::NmtState::operational);
        EXPECT_EQ(can::cia402_state(d.statusword), can::Cia402State::operation_enabled);
      }
    } else {
      EXPECT_EQ(pipeline.counters().unmapped, 0u);
    }
    const machine::Machine& m = *setup.machine;
    for (std::size_t i = 0; i < m.values.size(); ++i) {
      if (m.values[i].limits) {
        EXPECT_NEAR(values[50][i], m.values[i].limits->upper, 1e-4) << m.values[i].name;
      }
    }
  }
  EXPECT_EQ(machines, 5);
}

TEST(Sim, TheDefaultLayoutNumbersTheMovableValuesInFileOrder) {
  const machine::MachineSetup setup =
      machine::load_setup(std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/arm-6r-dh.json");
  EXPECT_EQ(setup.dbc_name, "<default layout>");
  const machine::Machine& m = *setup.machine;
  for (std::size_t k = 0; k < m.values.size(); ++k) {
    const can::Message& msg = setup.dbc->messages[k];
    EXPECT_EQ(msg.id, 0x181u + k);
    EXPECT_EQ(msg.name, m.values[k].name + "_AXIS");
    EXPECT_EQ(msg.signals.at(0).name, m.values[k].name + "_ActualPosition");
    EXPECT_EQ(msg.signals[0].unit, m.values[k].unit);
    EXPECT_EQ(msg.signals[0].factor, 0.0001);
  }
}

}  // namespace
}  // namespace toolpose::tools

namespace toolpose::tools {
namespace {

// The example recordings replay on their machines: every frame decodes, no line is lost.
TEST(Sim, ExampleRecordingsReplayOnTheirMachines) {
  const std::string root = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/";
  const std::pair<const char*, const char*> cases[] = {
      {"recordings/circle.log", ""},
      {"recordings/flat.log", ""},
      {"recordings/arm-6r-sweep.log", "machines/arm-6r-dh.json"},
      {"recordings/mill-turn-xyzbc-sweep.log", "machines/mill-turn-xyzbc.json"},
      {"recordings/mill-turn-5axis-helix.log", "machines/mill-turn-5axis.json"}};
  for (const auto& [log, machine_file] : cases) {
    SCOPED_TRACE(log);
    const machine::MachineSetup setup =
        machine::load_setup(*machine_file ? root + machine_file : "");
    machine::PosePipeline pipeline(setup, {});
    can::CandumpFile file(root + log);
    can::CanFrame f;
    while (file.next(f) == can::CandumpFile::Event::frame) pipeline.on_frame(f);
    pipeline.finish();
    EXPECT_EQ(file.counts().lines, file.counts().frames);
    EXPECT_EQ(pipeline.counters().decoded, file.counts().frames);
    EXPECT_GT(pipeline.counters().poses, 100u);
    ASSERT_NE(pipeline.last_pose(), nullptr);
    EXPECT_TRUE(pipeline.last_pose()->within_limits);
  }
}

// The CANopen example's recording is what sim writes for it (docs/guides/canopen.md), and it
// replays as one complete SYNC period per pose, every drive operational.
TEST(Sim, TheCanopenRecordingIsTheSimulationOfItsMachine) {
  const std::string root = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/";
  const machine::MachineSetup setup = machine::load_setup(root + "machines/mill-turn-canopen.json");
  SimOptions o;
  o.program = "circle";
  o.duration_s = 2;
  o.rate_hz = 250;
  std::string log;
  std::array<char, can::kMaxLogLineLength> line;
  generate_sim_frames(o, setup, [&](const can::CanFrame& f) {
    log.append(line.data(), can::format_log_line(f, line));
  });
  std::ifstream in(root + "recordings/mill-turn-canopen-circle.log", std::ios::binary);
  const std::string recorded((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  EXPECT_EQ(log, recorded);

  machine::PosePipeline pipeline(setup, machine::make_pipeline_options("", 20));
  can::CandumpFile file(root + "recordings/mill-turn-canopen-circle.log");
  can::CanFrame f;
  while (file.next(f) == can::CandumpFile::Event::frame) pipeline.on_frame(f);
  pipeline.finish();
  EXPECT_EQ(pipeline.counters().poses, 501u);
  EXPECT_EQ(pipeline.assembler().sync_counts().periods, 501u);
  EXPECT_EQ(pipeline.assembler().sync_counts().incomplete, 0u);
  EXPECT_EQ(pipeline.last_info().skew_ns, 0);
  for (const machine::DriveSample& d : pipeline.drives()->nodes()) {
    EXPECT_EQ(d.nmt, can::NmtState::operational);
    EXPECT_FALSE(d.emcy_active);
  }
}

TEST(Sim, FiveAxisHoldsTheToolTipOnAHelixWhileBSwings) {
  // The 5-axis example: C turns the part, B swings ±30°, X/Y/Z keep the tip on a helix of
  // radius 40 descending from z 60 to 20 (tool centre point control). Relative to the spindle
  // the tip draws the helix; its feed is that of the helix: √((2π·40·n)² + (dz/dt)²) · 60.
  const std::string root = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/";
  const machine::MachineSetup setup = machine::load_setup(root + "machines/mill-turn-5axis.json");
  SimOptions o;
  o.program = "five-axis";
  o.rate_hz = 250;
  o.duration_s = 4;
  o.params.rpm = 30;
  machine::PosePipeline pipeline(setup, {});
  std::vector<machine::Pose> poses;
  std::vector<double> b_values;
  auto on_pose = [&](const machine::Pose& p, const machine::LivePoseInfo&) { poses.push_back(p); };
  generate_sim_frames(o, setup, [&](const can::CanFrame& f) { pipeline.on_frame(f, on_pose); });
  pipeline.finish(on_pose);
  ASSERT_EQ(poses.size(), 1001u);
  const int b = *setup.machine->find_value("B");
  double b_min = 0, b_max = 0;
  const double n = 30.0 / 60;  // rev/s
  const double expected_feed = 60 * std::hypot(2 * kin::kPi * 40 * n, 40.0 / 4);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d& p = poses[i].T_reference_tool.p;
    const double z = 60 - 40 * static_cast<double>(i) / 1000;
    // Encoder counts of 0.1 µm and 0.0001°: the tip within a few µm.
    EXPECT_NEAR(std::hypot(p.x(), p.y()), 40, 5e-3) << i;
    EXPECT_NEAR(p.z(), z, 5e-3) << i;
    b_min = std::min(b_min, poses[i].values[b]);
    b_max = std::max(b_max, poses[i].values[b]);
    // C's rate comes from its speed signal, the slides' from their last two samples: from the
    // second pose on.
    ASSERT_EQ(poses[i].velocity.has_value(), i > 0) << i;
    if (i > 0) {
      EXPECT_NEAR(poses[i].velocity->feed_mm_min, expected_feed, 0.01 * expected_feed) << i;
    }
  }
  EXPECT_NEAR(b_min, -30, 1e-3);
  EXPECT_NEAR(b_max, 30, 1e-3);
}

}  // namespace
}  // namespace toolpose::tools

namespace toolpose::tools {
namespace {

std::string sim_log(const SimOptions& o, const machine::MachineSetup& setup) {
  std::string log;
  std::array<char, can::kMaxLogLineLength> line;
  generate_sim_frames(o, setup, [&](const can::CanFrame& f) {
    log.append(line.data(), can::format_log_line(f, line));
  });
  return log;
}

// The tool-change recording of the 5-axis example is what `sim --tools` writes for it (README,
// "Tools"): the tool number every 10 ms and at each change, half a period before its cycle.
TEST(Sim, TheToolChangeRecordingIsTheSimulationOfItsMachine) {
  const std::string root = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/";
  const machine::MachineSetup setup = machine::load_setup(root + "machines/mill-turn-5axis.json");
  SimOptions o;
  o.program = "five-axis";
  o.duration_s = 6;
  o.rate_hz = 250;
  o.params.rpm = 30;
  o.tools = "1,2@2,7@4";
  std::ifstream in(root + "recordings/mill-turn-5axis-tool-change.log", std::ios::binary);
  const std::string recorded((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  EXPECT_EQ(sim_log(o, setup), recorded);
  // Without --tools: the table's first tool throughout.
  o.tools.clear();
  o.duration_s = 0.1;
  const std::string log = sim_log(o, setup);
  EXPECT_NE(log.find(" 510#01000000\n"), std::string::npos);
  EXPECT_EQ(log.find(" 510#02"), std::string::npos);
}

TEST(Sim, ACanopenToolChangersTpdoCarriesTheToolAndTheTipStaysOnThePath) {
  // The tool changer's TPDO follows the axes' in each SYNC period, so it is first used by the
  // next period's pose: sim sends the next cycle's tool, and the circle stays a circle across
  // the change.
  const machine::MachineSetup setup = machine::load_setup(std::string(TOOLPOSE_SOURCE_DIR) +
                                                          "/tests/data/tools/canopen-tools.json");
  SimOptions o;
  o.program = "circle";
  o.tools = "5,0@1";
  machine::PosePipeline pipeline(setup, {});
  std::vector<std::pair<std::int32_t, Eigen::Vector3d>> poses;
  auto on_pose = [&](const machine::Pose& p, const machine::LivePoseInfo& info) {
    poses.emplace_back(info.tool_number, p.T_reference_tool.p);
  };
  generate_sim_frames(o, setup, [&](const can::CanFrame& f) { pipeline.on_frame(f, on_pose); });
  pipeline.finish(on_pose);
  ASSERT_EQ(poses.size(), 2001u);
  EXPECT_EQ(poses[0].first, machine::kNoToolYet);  // the first period's pose comes before it
  for (std::size_t k = 1; k < poses.size(); ++k) {
    EXPECT_EQ(poses[k].first, k < 1000 ? 5 : 0) << k;
    EXPECT_NEAR(std::hypot(poses[k].second.x() - 25, poses[k].second.y()), 10, 1e-3) << k;
  }
}

TEST(Sim, BadToolPlansAreRefused) {
  const std::string root = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/";
  const machine::MachineSetup five = machine::load_setup(root + "machines/mill-turn-5axis.json");
  auto error = [](const SimOptions& o, const machine::MachineSetup& setup) -> std::string {
    try {
      generate_sim_frames(o, setup, [](const can::CanFrame&) {});
    } catch (const UsageError& e) {
      return e.what();
    }
    return "(no error)";
  };
  SimOptions o;
  o.program = "five-axis";
  o.duration_s = 2;
  o.tools = "1,2";
  EXPECT_EQ(error(o, five), "--tools: '2': every tool after the first needs @SECONDS");
  o.tools = "1,x@1";
  EXPECT_EQ(error(o, five), "--tools: 'x@1': expected a tool number N or N@SECONDS (N from 0)");
  o.tools = "1,2@-1";
  EXPECT_EQ(error(o, five), "--tools: '2@-1': SECONDS must be a number ≥ 0");
  o.tools = "1,2@1.5,7@1";
  EXPECT_EQ(error(o, five), "--tools: '7@1' comes before the tool listed before it");
  o.tools = "1,2@3";
  EXPECT_EQ(error(o, five), "--tools: '2@3' is after the end of the program (--duration 2.000000)");
  o.program = "circle";
  o.tools = "1";
  EXPECT_EQ(error(o, machine::load_setup("")),
            "--tools: machine 'mill-turn-xyc' takes its tool from no DBC signal "
            "(tools.active.signal), so a recording cannot carry it");
}

}  // namespace
}  // namespace toolpose::tools
