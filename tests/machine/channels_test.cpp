// Channels in machine files (docs/interface.md, "Channels and buses"): parsing, the joints each
// channel owns, the machine a channel's pipeline runs on, the errors.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "toolpose/can/dbc.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/machine/pose_pipeline.hpp"

namespace toolpose::machine {
namespace {

// A twin-spindle mill-turn in small: a head (X1, B1) over the main spindle C1, a turret (Z2, X2)
// below, a sub-spindle C2 on its slide W facing the main one. The lower channel's reference is
// picked by a PLC signal.
const std::string kTwoChannels = R"({
  "format": "toolpose-machine/1",
  "name": "twin",
  "joints": [
    {"name": "C1", "type": "continuous", "parent": "base", "child": "main_spindle", "axis": [0, 0, 1]},
    {"name": "W", "type": "prismatic", "parent": "base", "child": "sub_slide", "axis": [0, 0, 1],
     "origin": {"xyz": [0, 0, 900]}},
    {"name": "C2", "type": "continuous", "parent": "sub_slide", "child": "sub_spindle",
     "axis": [0, 0, 1], "origin": {"rpy": [0, 180, 0]}},
    {"name": "X1", "type": "prismatic", "parent": "base", "child": "x1", "axis": [1, 0, 0]},
    {"name": "B1", "type": "revolute", "parent": "x1", "child": "head", "axis": [0, 1, 0],
     "limits": {"lower": -120, "upper": 120}},
    {"name": "Z2", "type": "prismatic", "parent": "base", "child": "z2", "axis": [0, 0, 1]},
    {"name": "X2", "type": "prismatic", "parent": "z2", "child": "turret", "axis": [1, 0, 0]}
  ],
  "channels": [
    {"name": "upper", "tool_frame": "tip_upper", "reference_frame": "main_spindle",
     "tools": {"mount_frame": "head", "tip_frame": "tip_upper",
               "table": [{"number": 1, "pocket": 1, "offset": [0, 0, 120]}]}},
    {"name": "lower", "tool_frame": "turret",
     "reference": {"signal": "PLC_STATUS.LowerWorkholding",
                   "frames": {"1": "main_spindle", "2": "sub_spindle"}}}
  ]
})";

Machine parse(const std::string& text) {
  return parse_machine(text, "twin.json", "/machines");
}

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const MachineFileError& e) {
    return e.what();
  }
  return "(accepted)";
}

std::string replaced(const std::string& from, const std::string& to) {
  std::string s = kTwoChannels;
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return s.replace(pos, from.size(), to);
}

std::vector<std::string> value_names(const Machine& m, const Channel& c) {
  std::vector<std::string> out;
  for (int v : c.values) out.push_back(m.values[v].name);
  return out;
}

TEST(Channels, EachChannelOwnsTheJointsBetweenItsToolAndItsReferences) {
  const Machine m = parse(kTwoChannels);
  ASSERT_EQ(m.channels.size(), 2u);
  EXPECT_TRUE(m.channels_given);
  const Channel& upper = m.channels[0];
  const Channel& lower = m.channels[1];
  EXPECT_EQ(upper.name, "upper");
  EXPECT_EQ(m.model.frame_name(upper.tool_index), "tip_upper");
  EXPECT_EQ(m.model.frame_name(upper.reference_index), "main_spindle");
  EXPECT_EQ(value_names(m, upper), (std::vector<std::string>{"C1", "X1", "B1"}));
  // Both references' paths: the main spindle's C1 and the sub-spindle's W and C2.
  EXPECT_EQ(value_names(m, lower), (std::vector<std::string>{"C1", "W", "C2", "Z2", "X2"}));
  ASSERT_TRUE(lower.reference);
  EXPECT_EQ(lower.reference->message, "PLC_STATUS");
  EXPECT_EQ(lower.reference->signal, "LowerWorkholding");
  ASSERT_EQ(lower.reference->frames.size(), 2u);
  EXPECT_EQ(lower.reference->frames[1].value, 2);
  EXPECT_EQ(m.model.frame_name(lower.reference->frames[1].frame_index), "sub_spindle");
  // Before the signal's first value: the first frame listed.
  EXPECT_EQ(lower.reference_frame, "main_spindle");
  // The machine's own pair and tools are the first channel's.
  EXPECT_EQ(m.tool_frame, "tip_upper");
  EXPECT_EQ(m.reference_frame, "main_spindle");
  ASSERT_TRUE(m.tools);
  EXPECT_EQ(m.tools->tip_frame, "tip_upper");
  EXPECT_FALSE(lower.tools);
}

TEST(Channels, AFileWithoutChannelsHasTheChannelMainWithEveryValue) {
  const Machine& m = default_machine();
  ASSERT_EQ(m.channels.size(), 1u);
  EXPECT_FALSE(m.channels_given);
  EXPECT_EQ(m.channels[0].name, "main");
  EXPECT_EQ(m.channels[0].tool_index, m.tool_index);
  EXPECT_EQ(m.channels[0].reference_index, m.reference_index);
  EXPECT_EQ(m.channels[0].values.size(), m.values.size());
  // Its machine-file form is unchanged: no `channels`.
  EXPECT_FALSE(machine_to_json(m).contains("channels"));
}

TEST(Channels, AChannelsMachineHasOnlyItsJointsAxesAndFrames) {
  const Machine m = parse(kTwoChannels);
  const Machine lower = channel_machine(m, 1);
  EXPECT_EQ(lower.tool_frame, "turret");
  EXPECT_EQ(lower.reference_frame, "main_spindle");
  ASSERT_EQ(lower.values.size(), 5u);
  EXPECT_EQ(lower.values[0].name, "C1");
  EXPECT_EQ(lower.values[0].q_index, m.values[0].q_index);  // its place in the configuration
  // The default layout's axes of the lower channel's joints, no others.
  ASSERT_EQ(lower.axes.size(), 5u);
  EXPECT_EQ(lower.axes[1].joint, "W");
  EXPECT_FALSE(lower.tools);
  ASSERT_EQ(lower.channels.size(), 1u);
  EXPECT_EQ(lower.channels[0].name, "lower");
  EXPECT_EQ(lower.channels[0].values.size(), 5u);

  // The channel's pose on its own machine equals the pose of its pair on the whole machine.
  const std::vector<double> all = {30, 0, 0, 50, 20, 0, 0};  // C1 W C2 X1 B1 Z2 X2
  const Machine upper = channel_machine(m, 0);
  ASSERT_EQ(upper.values.size(), 3u);  // C1 X1 B1
  PoseSolver whole(m, default_frames(m));
  PoseSolver own(upper);
  Pose a, b;
  whole.solve(all, kinematics::EulerOrder::ZYX, a);
  own.solve(std::vector<double>{30, 50, 20}, kinematics::EulerOrder::ZYX, b);
  EXPECT_TRUE(a.T_reference_tool.p.isApprox(b.T_reference_tool.p, 1e-12));
  EXPECT_TRUE(a.T_reference_tool.R.isApprox(b.T_reference_tool.R, 1e-12));
}

TEST(Channels, FindChannelNamesTheChannelsWhenTheNameIsUnknown) {
  const Machine m = parse(kTwoChannels);
  EXPECT_EQ(find_channel(m, "lower").name, "lower");
  try {
    find_channel(m, "middle");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown channel 'middle' (channels: upper, lower)");
  }
}

TEST(Channels, TheMachineFileFormKeepsTheChannels) {
  const Machine m = parse(kTwoChannels);
  const nlohmann::ordered_json doc = machine_to_json(m);
  EXPECT_FALSE(doc.contains("tool_frame"));
  EXPECT_FALSE(doc.contains("tools"));
  ASSERT_EQ(doc["channels"].size(), 2u);
  EXPECT_EQ(doc["channels"][1]["reference"]["signal"], "PLC_STATUS.LowerWorkholding");
  EXPECT_EQ(doc["channels"][1]["reference"]["frames"]["2"], "sub_spindle");
  EXPECT_EQ(doc["channels"][0]["tools"]["tip_frame"], "tip_upper");
  // And it loads again to the same channels.
  const Machine again = parse(doc.dump());
  ASSERT_EQ(again.channels.size(), 2u);
  EXPECT_EQ(again.channels[1].values, m.channels[1].values);
  EXPECT_EQ(again.channels[0].tool_index, m.channels[0].tool_index);
}

TEST(Channels, BadChannelsAreRefusedNamingThePath) {
  EXPECT_EQ(error_of(replaced(R"("name": "lower")", R"("name": "upper")")),
            "twin.json: channels[1].name: channel 'upper' is listed twice");
  EXPECT_EQ(error_of(replaced(R"("name": "lower")", R"("name": "lower one")")),
            "twin.json: channels[1].name: 'lower one' is not a channel name: letters, digits, _ "
            "and - only");
  EXPECT_EQ(error_of(replaced(R"("tool_frame": "turret")", R"("tool_frame": "turet")")),
            "twin.json: channels[1].tool_frame: unknown frame 'turet' (frames: base, "
            "main_spindle, sub_slide, sub_spindle, x1, head, tip_upper, z2, turret)");
  EXPECT_EQ(error_of(replaced(R"("2": "sub_spindle")", R"("2": "sub")")),
            "twin.json: channels[1].reference.frames.2: unknown frame 'sub' (frames: base, "
            "main_spindle, sub_slide, sub_spindle, x1, head, tip_upper, z2, turret)");
  EXPECT_EQ(error_of(replaced(R"("2": "sub_spindle")", R"("two": "sub_spindle")")),
            "twin.json: channels[1].reference.frames.two: a key is the signal's value, an "
            "integer (\"1\")");
  EXPECT_EQ(
      error_of(replaced(R"("reference_frame": "main_spindle",)", "")),
      "twin.json: channels[0]: missing: reference_frame (a fixed reference) or reference (one "
      "picked by a signal)");
  EXPECT_EQ(error_of(replaced(R"("channels": [)", R"("tool_frame": "turret", "channels": [)")),
            "twin.json: tool_frame: goes into each channel when the machine has channels");
  EXPECT_EQ(error_of(replaced(R"("mount_frame": "head")", R"("mount_frame": "hed")")),
            "twin.json: channels[0].tools.mount_frame: unknown frame 'hed' (frames: base, "
            "main_spindle, sub_slide, sub_spindle, x1, head, z2, turret)");
  EXPECT_EQ(
      error_of(replaced(
          R"({"name": "lower", "tool_frame": "turret",)",
          R"({"name": "lower", "tool_frame": "turret", "tools": {"mount_frame": "turret", "tip_frame": "tip_upper"},)")),
      "twin.json: channels[1].tools.tip_frame: tip frame 'tip_upper' is another "
      "channel's: give each channel's tools their own tip_frame");
  const std::string head = kTwoChannels.substr(0, kTwoChannels.find(R"("channels")"));
  EXPECT_EQ(error_of(head + R"("channels": []})"),
            "twin.json: channels: expected a non-empty array of channels");
}

// The same machine on a DBC (tests/data/machines/twin/): each axis its message (int32, 0.001 mm
// or deg), the PLC's status with the lower channel's workholding spindle (1 main, 2 sub).
const std::string kTwin = std::string(TOOLPOSE_SOURCE_DIR) + "/tests/data/machines/twin/twin.json";

can::CanFrame frame(std::uint32_t id, std::int64_t raw, std::int64_t t_ns, std::uint8_t size = 4) {
  can::CanFrame f;
  f.id = id;
  f.length = size;
  f.timestamp_ns = t_ns;
  const auto u = static_cast<std::uint32_t>(raw);
  for (int i = 0; i < 4; ++i) f.data[i] = static_cast<std::uint8_t>(u >> (8 * i));
  return f;
}

struct Formed {
  std::string reference;
  Eigen::Vector3d position;
  bool valid;
  std::uint64_t sequence;
};

// The lower channel: its reference follows the PLC's signal, from the first pose at or after the
// frame that switches it; a value that names no frame keeps the one before, not valid, counted.
TEST(Channels, ASignalPicksTheReferenceFromThePoseAtOrAfterItsFrame) {
  const MachineSetup loaded = load_setup(kTwin);
  const Machine& whole = *loaded.machine;
  const MachineSetup setup = channel_setup(loaded, 1);
  PosePipeline pipeline(setup, make_pipeline_options("cycle", 20));
  std::vector<Formed> poses;
  auto on_pose = [&](const Pose& pose, const LivePoseInfo& info) {
    poses.push_back({setup.machine->model.frame_name(pose.frames.reference),
                     pose.T_reference_tool.p, live_pose_valid(*setup.machine, pose, info),
                     info.sequence});
  };
  // C1 = 30°, W = 400 mm, C2 = 10°, Z2 = 250 mm, X2 = 80 mm: every lower axis once a cycle.
  auto cycle = [&](std::int64_t t) {
    for (std::uint32_t id : {257u, 258u, 259u, 262u, 263u}) {
      const std::int64_t raw = id == 257   ? 30000
                               : id == 258 ? 400000
                               : id == 259 ? 10000
                               : id == 262 ? 250000
                                           : 80000;
      pipeline.on_frame(frame(id, raw, t), on_pose);
      t += 100'000;
    }
  };
  const std::int64_t ms = 1'000'000;
  cycle(1 * ms);
  pipeline.on_frame(frame(768, 2, 5 * ms, 1), on_pose);  // the part is in the sub-spindle
  cycle(10 * ms);
  pipeline.on_frame(frame(768, 7, 15 * ms, 1), on_pose);  // no such spindle
  cycle(20 * ms);
  pipeline.on_frame(frame(768, 1, 25 * ms, 1), on_pose);
  cycle(30 * ms);
  pipeline.finish(on_pose);
  ASSERT_EQ(poses.size(), 4u);
  EXPECT_EQ(poses[0].reference, "main_spindle");
  EXPECT_EQ(poses[1].reference, "sub_spindle");
  EXPECT_EQ(poses[2].reference, "sub_spindle");  // the value 7 names none: the one before
  EXPECT_EQ(poses[3].reference, "main_spindle");
  EXPECT_TRUE(poses[0].valid);
  EXPECT_TRUE(poses[1].valid);
  EXPECT_FALSE(poses[2].valid);
  EXPECT_TRUE(poses[3].valid);
  EXPECT_EQ(poses[3].sequence, 4u);
  EXPECT_EQ(pipeline.counters().reference_errors, 1u);
  EXPECT_EQ(pipeline.counters().reference_changes, 3u);
  // Each against the pair's pose on the whole machine at the same values.
  const std::vector<double> all = {30, 400, 10, 0, 0, 250, 80};  // C1 W C2 X1 B1 Z2 X2
  for (const char* reference : {"main_spindle", "sub_spindle"}) {
    PoseSolver solver(whole,
                      {*whole.model.find_frame(reference), *whole.model.find_frame("turret")});
    Pose expected;
    solver.solve(all, kinematics::EulerOrder::ZYX, expected);
    const Formed& got = poses[reference == std::string("main_spindle") ? 0 : 1];
    EXPECT_TRUE(got.position.isApprox(expected.T_reference_tool.p, 1e-9))
        << reference << ": " << got.position.transpose() << " vs "
        << expected.T_reference_tool.p.transpose();
  }
  // The lower channel's machine binds the selector; the upper one's has none.
  EXPECT_EQ(pipeline.decoder().reference_bound().signal->name, "LowerWorkholding");
}

// A selector signal that is a joint's already is refused naming the channel's path.
TEST(Channels, TheSelectorNeedsASignalOfItsOwn) {
  const MachineSetup loaded = load_setup(kTwin);
  Machine whole = *loaded.machine;
  whole.channels[1].reference->message.clear();
  whole.channels[1].reference->signal = "W_Pos";
  try {
    AxisDecoder decoder(channel_machine(whole, 1), *loaded.dbc);
    FAIL() << "accepted";
  } catch (const InputFileError& e) {
    EXPECT_EQ(std::string(e.what()),
              kTwin +
                  ": channels[1].reference.signal: W_Pos is bound to joint W already: "
                  "the reference's selector needs a signal of its own");
  }
}

}  // namespace
}  // namespace toolpose::machine
