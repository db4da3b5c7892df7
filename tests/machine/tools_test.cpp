// Tools (docs/interface.md, "Tools"): the LinuxCNC table reader, the machine file's `tools`, the
// tip frame in the kinematics, and which tool a pose uses.
#include "toolpose/machine/tools.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/count_allocations.hpp"
#include "toolpose/can/candump_file.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/machine/pose_pipeline.hpp"

namespace toolpose::machine {
namespace {

const std::string kSource = TOOLPOSE_SOURCE_DIR;
const std::string kFiveAxis = kSource + "/examples/machines/mill-turn-5axis.json";

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string parse_error(std::string_view text) {
  try {
    parse_tool_table(text, "t.tbl");
  } catch (const InputFileError& e) {
    return e.what();
  }
  return "(no error)";
}

// --- The LinuxCNC reader, on tables laid out as LinuxCNC's own configs write them ---

TEST(ToolTable, ReadsLinuxCncsSimTableAsWritten) {
  // configs/sim/axis/sim.tbl's layout: Z before D, `D.005`, a comment with a trailing blank.
  const ToolTable t = parse_tool_table(read(kSource + "/tests/data/tools/sim-style.tbl"), "sim");
  ASSERT_EQ(t.tools.size(), 5u);
  EXPECT_EQ(t.tools[0].number, 1);  // sorted by number
  EXPECT_EQ(t.tools[0].comment, "1/8 end mill");
  EXPECT_DOUBLE_EQ(t.tools[0].offset_mm.z(), 0.511);
  EXPECT_DOUBLE_EQ(*t.tools[0].diameter_mm, 0.125);
  const Tool* four = t.find(4);
  ASSERT_NE(four, nullptr);
  EXPECT_DOUBLE_EQ(*four->diameter_mm, 0.005);
  EXPECT_EQ(four->offset_mm, Eigen::Vector3d::Zero());
  ASSERT_NE(t.find(99999), nullptr);
  EXPECT_EQ(t.find(99999)->pocket, 99999);
  EXPECT_EQ(t.find(5), nullptr);
  EXPECT_EQ(t.find(0), nullptr);
}

TEST(ToolTable, ReadsDiameterFirstLayoutsAndSharedPockets) {
  // gmoccapy's layout: D before Z, six decimals, signed; T18 sits in pocket 1 as T1 in 101.
  const ToolTable t = parse_tool_table(read(kSource + "/tests/data/tools/gmoccapy-style.tbl"), "g");
  ASSERT_EQ(t.tools.size(), 3u);
  EXPECT_DOUBLE_EQ(t.find(1)->offset_mm.z(), -12.712898);
  EXPECT_EQ(t.find(1)->pocket, 101);
  EXPECT_EQ(t.find(18)->pocket, 1);
  EXPECT_EQ(t.find(2)->comment, "3/4 2 flute");
}

TEST(ToolTable, ReadsLatheTablesWithCrlfCommentsLowerCaseAndExponents) {
  const ToolTable t = parse_tool_table(read(kSource + "/tests/data/tools/lathe-crlf.tbl"), "l");
  ASSERT_EQ(t.tools.size(), 3u);
  const Tool& one = *t.find(1);
  EXPECT_DOUBLE_EQ(one.offset_mm.x(), -120);
  EXPECT_DOUBLE_EQ(one.offset_mm.z(), -25);
  // I, J, Q (lathe angles and orientation) are kept as written, not applied.
  EXPECT_EQ(one.other_words, (std::vector<std::string>{"I+26.000000", "J+86.000000", "Q2"}));
  EXPECT_EQ(one.comment, "60 Grad vorn");
  EXPECT_EQ(t.find(5)->comment,
            "Einstichstahl R\xc3\xbc"
            "ck");                // UTF-8 kept, the CR dropped
  const Tool& nine = *t.find(9);  // lower case, an exponent, no newline at the end
  EXPECT_DOUBLE_EQ(nine.offset_mm.x(), 10);
  EXPECT_DOUBLE_EQ(nine.offset_mm.z(), -25);
  EXPECT_FALSE(nine.diameter_mm);
}

TEST(ToolTable, EveryErrorNamesLineColumnAndReason) {
  EXPECT_EQ(parse_error("T1 P1 Z+12.5.3\n"),
            "t.tbl:1:8: malformed number '+12.5.3' after Z (expected a decimal number such as "
            "+120.5)");
  EXPECT_EQ(parse_error("T1 P1 Z1\n\nT1 P2 Z3\n"),
            "t.tbl:3:1: tool 1 listed twice (first on line 1)");
  EXPECT_EQ(parse_error("; header\n  P3 Z10 ;no T\n"), "t.tbl:2:3: missing tool number T");
  EXPECT_EQ(parse_error("T0 P0 Z10\n"),
            "t.tbl:1:2: the tool number T must be positive, got '0' (tool 0 is \"no tool\" and "
            "is not listed)");
  EXPECT_EQ(parse_error("T-4 P1\n"),
            "t.tbl:1:2: the tool number T must be positive, got '-4' (tool 0 is \"no tool\" and "
            "is not listed)");
  EXPECT_EQ(parse_error("T1.5 P1\n"),
            "t.tbl:1:2: the tool number T must be a whole number, got '1.5'");
  EXPECT_EQ(parse_error("T2 Z1\n"), "t.tbl:1:1: missing pocket P");
  EXPECT_EQ(parse_error("T2 P-1\n"), "t.tbl:1:5: the pocket P must not be negative, got '-1'");
  EXPECT_EQ(
      parse_error("T2 P2 K5\n"),
      "t.tbl:1:7: unknown word 'K5' (expected T, P, X, Y, Z, A, B, C, U, V, W, D, I, J or Q)");
  EXPECT_EQ(parse_error("T2 P2 Z1 Z2\n"), "t.tbl:1:10: word Z given twice on one line");
  EXPECT_EQ(parse_error("T2 P2 Z\n"),
            "t.tbl:1:8: malformed number '' after Z (expected a decimal number such as +120.5)");
  EXPECT_EQ(parse_error("T2 P2 Zinf\n"),
            "t.tbl:1:8: malformed number 'inf' after Z (expected a decimal number such as +120.5)");
  EXPECT_EQ(
      parse_error("T2 P2 Z0x10\n"),
      "t.tbl:1:8: malformed number '0x10' after Z (expected a decimal number such as +120.5)");
}

TEST(ToolTable, BlankAndCommentLinesAreSkippedAndAnEmptyTableIsEmpty) {
  EXPECT_TRUE(parse_tool_table("", "e").tools.empty());
  EXPECT_TRUE(parse_tool_table("\n  \n; only a comment\n;\n", "e").tools.empty());
}

TEST(ToolTable, WrittenAsLinuxCncWritesItAndReadBackTheSame) {
  const ToolTable t = parse_tool_table(read(kSource + "/tests/data/tools/lathe-crlf.tbl"), "l");
  const std::string text = tool_table_text(t);
  EXPECT_EQ(text.substr(0, text.find('\n')),
            "T1 P1 X-120.000000 Y+0.000000 Z-25.000000 D+0.400000 I+26.000000 J+86.000000 Q2 "
            ";60 Grad vorn");
  const ToolTable back = parse_tool_table(text, "again");
  ASSERT_EQ(back.tools.size(), t.tools.size());
  for (std::size_t k = 0; k < t.tools.size(); ++k) {
    EXPECT_EQ(back.tools[k].number, t.tools[k].number);
    EXPECT_EQ(back.tools[k].pocket, t.tools[k].pocket);
    EXPECT_EQ(back.tools[k].offset_mm, t.tools[k].offset_mm);
    EXPECT_EQ(back.tools[k].diameter_mm, t.tools[k].diameter_mm);
    EXPECT_EQ(back.tools[k].comment, t.tools[k].comment);
    EXPECT_EQ(back.tools[k].other_words, t.tools[k].other_words);
  }
}

TEST(ToolTable, PutReplacesAndKeepsTheOrderEraseRemoves) {
  ToolTable t;
  auto tool = [](std::int32_t number, std::int32_t pocket) {
    Tool x;
    x.number = number;
    x.pocket = pocket;
    return x;
  };
  for (int n : {7, 2, 9}) t.put(tool(n, n));
  t.put(tool(2, 20));
  ASSERT_EQ(t.tools.size(), 3u);
  EXPECT_EQ(t.tools[0].number, 2);
  EXPECT_EQ(t.tools[0].pocket, 20);
  EXPECT_EQ(t.tools[2].number, 9);
  EXPECT_TRUE(t.erase(7));
  EXPECT_FALSE(t.erase(7));
  EXPECT_EQ(t.tools.size(), 2u);
}

// --- The machine file and the kinematics ---

// A machine with its tools inline, the tool frame the tip, the mount an X/Y/C slide's end.
std::string tool_machine(const std::string& tools, const std::string& tool_frame = "tool_tip") {
  return R"({"format": "toolpose-machine/1", "name": "m", "reference_frame": "spindle",
    "tool_frame": ")" +
         tool_frame + R"(",
    "joints": [
      {"name": "C", "type": "continuous", "parent": "base", "child": "spindle", "axis": [0, 0, 1]},
      {"name": "X", "type": "prismatic", "parent": "base", "child": "x", "axis": [1, 0, 0]},
      {"name": "Y", "type": "prismatic", "parent": "x", "child": "y", "axis": [0, 1, 0]},
      {"name": "mount", "type": "fixed", "parent": "y", "child": "tool_mount",
       "origin": {"xyz": [0, 0, 50], "rpy": [0, -90, 0]}}],
    "tools": )" +
         tools + "}";
}

std::string machine_error(const std::string& text) {
  try {
    parse_machine(text, "m.json", kSource);
  } catch (const InputFileError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(MachineTools, TheFiveAxisExampleHasItsTableAndSignal) {
  const Machine m = load_machine_file(kFiveAxis);
  ASSERT_TRUE(m.tools);
  EXPECT_EQ(m.tools->mount_frame, "tool_mount");
  EXPECT_EQ(m.tool_frame, "tool_tip");
  EXPECT_EQ(m.model.frame_name(m.tool_index), "tool_tip");
  EXPECT_EQ(m.model.frame_name(m.model.parent(m.tool_index)), "tool_mount");
  EXPECT_EQ(m.tools->table.tools.size(), 5u);
  EXPECT_EQ(m.tools->active.kind, ActiveToolSource::Kind::signal);
  EXPECT_EQ(m.tools->active.signal, "PLC_ToolState.ActiveTool");
  EXPECT_EQ(m.values.size(), 5u);  // the tip is no axis
}

TEST(MachineTools, ToolOneIsTheFixedToolTheExampleHadBefore) {
  // Before tools, the 5-axis example held its tool with a fixed joint 95.5 mm below the spindle
  // nose, turned 180° about x. Tool 1 is that tool: the same poses, bit for bit.
  const Machine with_tools = load_machine_file(kFiveAxis);
  std::string before = read(kFiveAxis);
  const std::string mount =
      R"({"name": "gauge_line", "type": "fixed", "parent": "milling_spindle", "child": "tool_mount",
     "origin": {"xyz": [0, 0, 0], "rpy": [180, 0, 0]}})";
  const std::string fixed =
      R"({"name": "tool_holder", "type": "fixed", "parent": "milling_spindle", "child": "tool_tip",
     "origin": {"xyz": [0, 0, -95.5], "rpy": [180, 0, 0]}})";
  ASSERT_NE(before.find(mount), std::string::npos);
  before.replace(before.find(mount), mount.size(), fixed);
  before.erase(before.find(",\n  \"tools\""), std::string::npos);
  before += "\n}\n";
  const Machine fixed_tool = parse_machine(before, "before.json", kSource + "/examples/machines");
  PoseSolver a(with_tools), b(fixed_tool);
  a.set_tool(with_tools.tools->table.find(1));
  Pose pa, pb;
  for (const std::vector<double>& v : std::vector<std::vector<double>>{
           {0, 0, 0, 0, 0}, {33, 120, -40, 17, 25}, {-361, -12.5, 80, -300, -119}}) {
    a.solve(v, kinematics::EulerOrder::ZYX, pa);
    b.solve(v, kinematics::EulerOrder::ZYX, pb);
    EXPECT_EQ((pa.T_reference_tool.p - pb.T_reference_tool.p).norm(), 0.0);
    EXPECT_LT((pa.T_reference_tool.R - pb.T_reference_tool.R).norm(), 1e-15);
  }
}

TEST(MachineTools, AnInlineToolsOffsetAndOrientationAreThoseOfAFixedJoint) {
  const Machine m = parse_machine(tool_machine(R"({"mount_frame": "tool_mount", "table": [
        {"number": 3, "pocket": 4, "offset": [1.5, -2, 120.5], "rpy": [10, 20, 30],
         "diameter": 10, "comment": "turned"}]})"),
                                  "m.json", kSource);
  std::string fixed = tool_machine("{}");
  fixed.erase(fixed.find(",\n    \"tools\""));
  fixed.insert(fixed.rfind(']'),
               R"(, {"name": "tip", "type": "fixed", "parent": "tool_mount", "child": "tool_tip",
                  "origin": {"xyz": [1.5, -2, 120.5], "rpy": [10, 20, 30]}})");
  fixed += "}";
  const Machine f = parse_machine(fixed, "f.json", kSource);
  PoseSolver a(m), b(f);
  a.set_tool(m.tools->table.find(3));
  Pose pa, pb;
  const std::vector<double> v{37, 11, -140};
  a.solve(v, kinematics::EulerOrder::ZYX, pa);
  b.solve(v, kinematics::EulerOrder::ZYX, pb);
  EXPECT_LT((pa.T_reference_tool.p - pb.T_reference_tool.p).norm(), 1e-12);
  EXPECT_LT((pa.T_reference_tool.R - pb.T_reference_tool.R).norm(), 1e-14);
  // Tool 0 and a tool the table does not list: the tip is the mount frame.
  const Machine mount_tool = with_frames(m, "", "tool_mount");
  PoseSolver c(mount_tool);
  Pose pc;
  c.solve(v, kinematics::EulerOrder::ZYX, pc);
  for (const Tool* t : {static_cast<const Tool*>(nullptr), m.tools->table.find(17)}) {
    a.set_tool(t);
    a.solve(v, kinematics::EulerOrder::ZYX, pa);
    EXPECT_EQ(pa.T_reference_tool.p, pc.T_reference_tool.p);
    EXPECT_EQ(pa.T_reference_tool.R, pc.T_reference_tool.R);
  }
}

// The poses at q ± h·q̇ (central differences of a pose).
std::pair<Pose, Pose> poses_around(PoseSolver& s, const std::vector<double>& q,
                                   const std::vector<double>& rate, double h) {
  std::vector<double> ahead(q.size()), behind(q.size());
  for (std::size_t i = 0; i < q.size(); ++i) {
    ahead[i] = q[i] + h * rate[i];
    behind[i] = q[i] - h * rate[i];
  }
  std::pair<Pose, Pose> out;
  s.solve(ahead, kinematics::EulerOrder::ZYX, out.first);
  s.solve(behind, kinematics::EulerOrder::ZYX, out.second);
  return out;
}

TEST(MachineTools, TheTipsVelocityIsTheDerivativeOfItsPosition) {
  // The tip's linear velocity from the Jacobian path equals central differences of its position,
  // for a long tool on the 5-axis head (B, Z and C moving).
  const Machine m = load_machine_file(kFiveAxis);
  PoseSolver s(m);
  s.set_tool(m.tools->table.find(7));
  const std::vector<double> v0{17, 33, 4, -20, 25};    // C X Y Z B
  const std::vector<double> rate{90, 3, -1, 2.5, 12};  // deg/s, mm/s
  Pose p;
  s.solve(v0, rate, kinematics::EulerOrder::ZYX, p);
  ASSERT_TRUE(p.velocity);
  const double h = 1e-5;
  const auto [pa, pb] = poses_around(s, v0, rate, h);
  const Eigen::Vector3d numeric = (pa.T_reference_tool.p - pb.T_reference_tool.p) / (2 * h);
  EXPECT_LT((numeric - p.velocity->linear_mm_s).norm(), 1e-5 * numeric.norm());
  // And a longer tool at the same joint rates moves its tip faster while B swings.
  s.set_tool(m.tools->table.find(3));
  Pose shorter;
  s.solve(v0, rate, kinematics::EulerOrder::ZYX, shorter);
  EXPECT_NE(shorter.velocity->linear_mm_s, p.velocity->linear_mm_s);
}

TEST(MachineTools, TheJacobianAndVelocityHoldFromAndToATurnedTip) {
  // A tool turned by rpy, the tip at either end of the pair: J·q̇ equals the velocity, and both
  // equal central differences of the pose (its position, and its rotation's rate as ω).
  const Machine base = parse_machine(tool_machine(R"({"mount_frame": "tool_mount", "table": [
        {"number": 5, "offset": [3, -4, 75], "rpy": [15, -30, 50]}]})"),
                                     "m.json", kSource);
  for (const auto& [reference, tool] : std::vector<std::pair<std::string, std::string>>{
           {"spindle", "tool_tip"}, {"tool_tip", "spindle"}, {"tool_tip", "x"}}) {
    SCOPED_TRACE(reference + " -> " + tool);
    const Machine m = with_frames(base, reference, tool);
    PoseSolver s(m);
    s.set_tool(m.tools->table.find(5));
    const std::vector<double> v0{40, 12, -7};     // C X Y
    const std::vector<double> rate{-25, 4, 1.5};  // deg/s, mm/s
    Pose p;
    s.solve(v0, rate, kinematics::EulerOrder::ZYX, p);
    ASSERT_TRUE(p.velocity);
    Eigen::Matrix<double, 6, Eigen::Dynamic> J;
    s.jacobian(v0, J);
    Eigen::Matrix<double, 6, 1> jq = J * Eigen::Vector3d(rate[0], rate[1], rate[2]);
    EXPECT_LT((jq.head<3>() - p.velocity->linear_mm_s).norm(), 1e-9);
    EXPECT_LT((jq.tail<3>() - p.velocity->angular_deg_s).norm(), 1e-9);
    const double h = 1e-6;
    const auto [pa, pb] = poses_around(s, v0, rate, h);
    const Eigen::Vector3d dp = (pa.T_reference_tool.p - pb.T_reference_tool.p) / (2 * h);
    EXPECT_LT((dp - p.velocity->linear_mm_s).norm(), 1e-5 * std::max(1.0, dp.norm()));
    // Ṙ·Rᵀ = [ω]×
    const Eigen::Matrix3d W = (pa.T_reference_tool.R - pb.T_reference_tool.R) / (2 * h) *
                              p.T_reference_tool.R.transpose();
    const Eigen::Vector3d w(W(2, 1), W(0, 2), W(1, 0));
    EXPECT_LT((kinematics::rad_to_deg(1.0) * w - p.velocity->angular_deg_s).norm(), 1e-5);
  }
}

TEST(MachineTools, FramePairsSeeTheTip) {
  const Machine m = with_frames(load_machine_file(kFiveAxis), "tool_tip", "spindle");
  PoseSolver s(m);
  s.set_tool(m.tools->table.find(2));
  Pose p;
  s.solve(std::vector<double>{0, 0, 0, 0, 0}, kinematics::EulerOrder::ZYX, p);
  const Machine d = load_machine_file(kFiveAxis);
  PoseSolver sd(d);
  sd.set_tool(d.tools->table.find(2));
  Pose pd;
  sd.solve(std::vector<double>{0, 0, 0, 0, 0}, kinematics::EulerOrder::ZYX, pd);
  const kinematics::Transform round = pd.T_reference_tool * p.T_reference_tool;
  EXPECT_LT(round.p.norm(), 1e-12);
}

TEST(MachineTools, AUrdfMachineTakesToolsAfterOneOfItsLinks) {
  // A robot's flange as the mount: the gripper's tip 150 mm out along the flange's z.
  const Machine m = parse_machine(
      R"({"format": "toolpose-machine/1", "urdf": "arm.urdf", "reference_frame": "base_link",
          "tool_frame": "tool_tip", "tools": {"mount_frame": "flange",
          "table": [{"number": 1, "offset": [0, 0, 150]}]}})",
      "robot.json", kSource + "/tests/data/urdf");
  ASSERT_TRUE(m.tools);
  const Machine flange = with_frames(m, "", "flange");
  PoseSolver tip(m), at_flange(flange);
  tip.set_tool(m.tools->table.find(1));
  std::vector<double> v(m.values.size(), 0.0);
  for (std::size_t k = 0; k < v.size(); ++k) v[k] = 10.0 * static_cast<double>(k + 1);
  Pose pt, pf;
  tip.solve(v, kinematics::EulerOrder::ZYX, pt);
  at_flange.solve(v, kinematics::EulerOrder::ZYX, pf);
  const Eigen::Vector3d expected = pf.T_reference_tool.p + 150 * pf.T_reference_tool.R.col(2);
  EXPECT_LT((pt.T_reference_tool.p - expected).norm(), 1e-9);
  EXPECT_EQ(m.values.size(), flange.values.size());
}

TEST(MachineTools, SavedMachinesLoadBackWithTheirTableInline) {
  const Machine m = load_machine_file(kFiveAxis);
  const nlohmann::ordered_json j = machine_to_json(m);
  ASSERT_TRUE(j.contains("tools"));
  EXPECT_EQ(j["tools"]["table"].size(), 5u);
  EXPECT_EQ(j["tools"]["active"]["signal"], "PLC_ToolState.ActiveTool");
  EXPECT_EQ(j["tools"]["table"][0]["comment"], "10 mm end mill, 3 flutes, HSK-A63");
  const Machine back = parse_machine(j.dump(), "saved.json", kSource + "/examples/machines");
  ASSERT_TRUE(back.tools);
  ASSERT_EQ(back.tools->table.tools.size(), 5u);
  EXPECT_EQ(back.tools->table.find(7)->offset_mm, m.tools->table.find(7)->offset_mm);
  EXPECT_EQ(back.tools->table.find(12)->diameter_mm, m.tools->table.find(12)->diameter_mm);
}

TEST(MachineTools, BadToolsAreRefusedNamingThePath) {
  EXPECT_EQ(machine_error(tool_machine(R"({"mount_frame": "nowhere"})")),
            "m.json: tools.mount_frame: unknown frame 'nowhere' (frames: base, spindle, x, y, "
            "tool_mount)");
  EXPECT_EQ(machine_error(tool_machine(R"({"mount_frame": "tool_mount", "tip_frame": "y"})")),
            "m.json: tools.tip_frame: frame 'y' is a frame of joint 'Y' already: the tip frame is "
            "a new frame (give tip_frame another name)");
  EXPECT_EQ(machine_error(tool_machine(R"({"mount_frame": "tool_mount", "table": [
              {"number": 3, "offset": [0, 0, 1]}, {"number": 3, "offset": [0, 0, 2]}]})")),
            "m.json: tools.table[1].number: tool 3 listed twice");
  EXPECT_EQ(machine_error(tool_machine(R"({"mount_frame": "tool_mount", "table": [
              {"number": 0, "offset": [0, 0, 1]}]})")),
            "m.json: tools.table[0].number: expected a positive whole number (tool 0 is \"no "
            "tool\")");
  EXPECT_EQ(machine_error(tool_machine(R"({"mount_frame": "tool_mount", "table": [
              {"number": 1, "offset": [0, 0]}]})")),
            "m.json: tools.table[0].offset: expected an array of 3 numbers");
  EXPECT_EQ(machine_error(tool_machine(R"({"mount_frame": "tool_mount", "table": "none.tbl"})")),
            "m.json: tools.table: " + kSource + "/none.tbl: cannot open tool table: no such file");
  EXPECT_EQ(machine_error(tool_machine(R"({"mount_frame": "tool_mount", "active": {"node": 3,
              "object": "0x2000"}})")),
            "m.json: tools.active: expected {\"signal\": \"NAME\"} (node and object are for "
            "CANopen machines)");
  EXPECT_EQ(machine_error(tool_machine(R"({"mount_frame": "tool_mount", "rack": 1})")),
            "m.json: tools.rack: unknown key (expected one of: mount_frame, tip_frame, table, "
            "active)");
  EXPECT_EQ(machine_error(tool_machine("{}")), "m.json: tools.mount_frame: missing (required)");
}

// --- Which tool a pose uses ---

can::CanFrame frame(std::uint32_t id, std::uint32_t counts, std::int64_t t,
                    std::uint8_t length = 8) {
  can::CanFrame f;
  f.id = id;
  f.length = length;
  f.timestamp_ns = t;
  for (int i = 0; i < 4; ++i) f.data[i] = static_cast<std::uint8_t>(counts >> (8 * i));
  return f;
}

constexpr std::uint32_t kToolId = 0x510;  // PLC_ToolState: ActiveTool at bits 0–15

struct Formed {
  std::int32_t tool;
  double z;  // the tip's z relative to the spindle
  std::string json;
};

class ToolTimeline : public ::testing::Test {
 protected:
  ToolTimeline() : setup_(load_setup(kFiveAxis)), pipeline_(setup_, {}) {}

  // One burst at t ms: the five axes 120 µs apart (all at 0), `tool_at_us` ≥ 0 puts a tool frame
  // that many µs after the burst's start.
  void burst(int t_ms, int tool_at_us = -1, std::uint32_t tool = 0) {
    const std::int64_t t0 = 1'000'000'000LL + t_ms * 1'000'000LL;
    for (int k = 0; k < 5; ++k) {
      if (tool_at_us >= 0 && tool_at_us <= k * 120) {
        feed(frame(kToolId, tool, t0 + tool_at_us * 1000LL, 4));
        tool_at_us = -1;
      }
      feed(frame(0x181 + static_cast<std::uint32_t>(k), 0, t0 + k * 120'000LL));
    }
    if (tool_at_us >= 0) feed(frame(kToolId, tool, t0 + tool_at_us * 1000LL, 4));
  }
  void feed(const can::CanFrame& f) {
    pipeline_.on_frame(f, [&](const Pose& p, const LivePoseInfo& info) {
      std::string json;
      append_live_pose_json(json, *setup_.machine, p, info);
      formed_.push_back({info.tool_number, p.T_reference_tool.p.z(), json});
    });
  }
  MachineSetup setup_;
  PosePipeline pipeline_;
  std::vector<Formed> formed_;
};

TEST_F(ToolTimeline, BeforeTheFirstToolNumberThePoseHasNoToolAndIsInvalid) {
  for (int k = 0; k < 4; ++k) burst(k);
  pipeline_.finish([&](const Pose& p, const LivePoseInfo& info) {
    formed_.push_back({info.tool_number, p.T_reference_tool.p.z(), ""});
  });
  ASSERT_EQ(formed_.size(), 4u);
  EXPECT_EQ(formed_[0].tool, kNoToolYet);
  const auto j = nlohmann::json::parse(formed_[0].json);
  EXPECT_TRUE(j["tool"].is_null());
  EXPECT_FALSE(j["valid"]);
}

TEST_F(ToolTimeline, APoseUsesTheNewestToolHeardAtOrBeforeItsTime) {
  burst(0, 500, 1);  // after the burst: from the next pose on (this one has no tool yet)
  burst(1);
  burst(2, 300, 2);  // between X's and C's samples of one cycle: this pose's own
  burst(3, 490, 7);  // after C (480 µs): the next pose's
  burst(4);
  burst(5);
  ASSERT_GE(formed_.size(), 5u);
  EXPECT_EQ(formed_[0].tool, kNoToolYet);
  EXPECT_EQ(formed_[1].tool, 1);
  EXPECT_EQ(formed_[2].tool, 2);
  EXPECT_EQ(formed_[3].tool, 2);
  EXPECT_EQ(formed_[4].tool, 7);
  // At every joint 0 the tip hangs below the mount by the tool's length: z falls with it.
  const double mount_z = formed_[0].z;
  EXPECT_NEAR(formed_[1].z, mount_z - 95.5, 1e-6);
  EXPECT_NEAR(formed_[2].z, mount_z - 120.25, 1e-6);
  EXPECT_NEAR(formed_[4].z, mount_z - 142.125, 1e-6);
  const auto j = nlohmann::json::parse(formed_[4].json);
  EXPECT_EQ(j["tool"]["number"], 7);
  EXPECT_EQ(j["tool"]["pocket"], 7);
  EXPECT_EQ(j["tool"]["offset"], nlohmann::json::parse("[0.0, 0.0, 142.125]"));
  EXPECT_EQ(j["tool"]["diameter"], 8.0);
  EXPECT_EQ(j["tool"]["comment"], "M8 tap");
  EXPECT_EQ(j["tool"]["known"], true);
  EXPECT_EQ(j["valid"], true);
  // The tool frame is no axis: it forms no pose of its own, and it counts as decoded.
  EXPECT_EQ(pipeline_.counters().decoded, pipeline_.counters().frames);
  EXPECT_EQ(pipeline_.counters().tool_changes, 3u);
}

TEST_F(ToolTimeline, AToolTheTableDoesNotListPutsTheTipAtTheMountAndInvalidatesThePose) {
  burst(0, 500, 0);
  burst(1, 500, 17);
  burst(2);
  burst(3);
  ASSERT_GE(formed_.size(), 3u);
  const auto none = nlohmann::json::parse(formed_[1].json);
  EXPECT_EQ(none["tool"], nlohmann::json::parse(R"({"number": 0, "known": true})"));
  EXPECT_EQ(none["valid"], true);
  const auto unknown = nlohmann::json::parse(formed_[2].json);
  EXPECT_EQ(unknown["tool"], nlohmann::json::parse(R"({"number": 17, "known": false})"));
  EXPECT_EQ(unknown["valid"], false);
  EXPECT_EQ(formed_[2].z, formed_[1].z);  // both at the mount frame
}

TEST_F(ToolTimeline, ChangingToolsAllocatesNothing) {
  for (int k = 0; k < 20; ++k) burst(k, 500, 1 + k % 2);
  const long before = test::allocations();
  std::size_t poses = formed_.size();
  for (int k = 20; k < 200; ++k) {
    const std::int64_t t0 = 1'000'000'000LL + k * 1'000'000LL;
    pipeline_.on_frame(frame(kToolId, k % 3 == 0 ? 2 : 7, t0 + 500'000, 4),
                       [&](const Pose&, const LivePoseInfo&) { ++poses; });
    for (int a = 0; a < 5; ++a) {
      pipeline_.on_frame(frame(0x181 + static_cast<std::uint32_t>(a), 0, t0 + a * 120'000LL),
                         [&](const Pose&, const LivePoseInfo&) { ++poses; });
    }
  }
  EXPECT_EQ(test::allocations() - before, 0);
  EXPECT_GT(poses, formed_.size() + 170);
}

TEST(CanopenTools, ANodesObjectGivesTheTool) {
  // The CANopen example with a tool changer as node 4 (its EDS maps 0x2000sub1, the tool in the
  // spindle, in TPDO1): its PDO after the SYNC of period 10 and every period after it.
  const MachineSetup setup = load_setup(kSource + "/tests/data/tools/canopen-tools.json");
  ASSERT_NE(setup.decoder->tool_bound().message, nullptr);
  EXPECT_EQ(setup.decoder->tool_bound().message->id, 0x184u);
  EXPECT_EQ(setup.decoder->tool_bound().signal->name, "0x2000sub1");
  PosePipeline pipeline(setup, {});
  std::vector<std::int32_t> tools;
  auto on_pose = [&](const Pose&, const LivePoseInfo& info) { tools.push_back(info.tool_number); };
  can::CandumpFile file(kSource + "/examples/recordings/mill-turn-canopen-circle.log");
  can::CanFrame f;
  int syncs = 0;
  while (file.next(f) == can::CandumpFile::Event::frame) {
    pipeline.on_frame(f, on_pose);
    if (f.id == 0x080 && ++syncs >= 10) {
      can::CanFrame tool = frame(0x184, 5 | 2 << 16, f.timestamp_ns + 10'000, 3);
      pipeline.on_frame(tool, on_pose);
    }
  }
  pipeline.finish(on_pose);
  ASSERT_GT(tools.size(), 100u);
  EXPECT_EQ(tools[0], kNoToolYet);
  EXPECT_EQ(tools[7], kNoToolYet);
  EXPECT_EQ(tools[9], 5);
  EXPECT_EQ(tools.back(), 5);
  EXPECT_EQ(pipeline.counters().tool_changes, 1u);
  EXPECT_EQ(pipeline.counters().unmapped, 0u);
}

TEST(ToolOptions, ToolNumberIsTheToolOfAMachineWithoutASignalAndRefusedWithoutTools) {
  MachineSetup setup = load_setup(kFiveAxis);
  EXPECT_THROW(resolve_pipeline_options(load_setup(""),
                                        [] {
                                          PipelineOptions o;
                                          o.tool_number = 3;
                                          return o;
                                        }()),
               std::invalid_argument);
  PipelineOptions o;
  o.tool_number = 2;  // on a machine whose tool comes from a signal: the tool until it is heard
  PosePipeline p(setup, o);
  EXPECT_EQ(p.tool_number(), 2);
}

}  // namespace
}  // namespace toolpose::machine
