#include "toolpose/machine/machine_file.hpp"

#include "toolpose/machine/json_reader.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "toolpose/kinematics/angles.hpp"

namespace toolpose::machine {
namespace {

const std::string kExamples = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/";

// A valid machine; each error case below changes one thing in it.
const std::string kValid = R"({
  "format": "toolpose-machine/1",
  "name": "m",
  "reference_frame": "spindle",
  "tool_frame": "tool",
  "joints": [
    {"name": "C", "type": "continuous", "parent": "base", "child": "spindle", "axis": [0, 0, 1]},
    {"name": "X", "type": "prismatic", "parent": "base", "child": "x_slide", "axis": [1, 0, 0],
     "limits": {"lower": -10, "upper": 300}},
    {"name": "B", "type": "revolute", "parent": "x_slide", "child": "head", "axis": [0, 1, 0],
     "limits": {"lower": -90, "upper": 90}},
    {"name": "mount", "type": "fixed", "parent": "head", "child": "tool",
     "origin": {"xyz": [0, 0, 0], "rpy": [0, -90, 0]}}
  ],
  "can": {"dbc": "layout.dbc"},
  "axes": {"X": {"signal": "X_AXIS.X_ActualPosition", "scale": 2, "offset": -1}}
})";

std::string replaced(const std::string& from, const std::string& to) {
  std::string s = kValid;
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return s.replace(pos, from.size(), to);
}

std::string error_of(const std::string& text) {
  try {
    parse_machine(text, "m.json", "/machines");
  } catch (const MachineFileError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(MachineFile, ValidFileLoads) {
  const Machine m = parse_machine(kValid, "m.json", "/machines");
  EXPECT_EQ(m.name, "m");
  EXPECT_EQ(m.model.frame_count(), 5);
  EXPECT_EQ(m.model.frame_name(m.reference_index), "spindle");
  EXPECT_EQ(m.model.frame_name(m.tool_index), "tool");
  ASSERT_EQ(m.values.size(), 3u);
  EXPECT_EQ(m.values[0].name, "C");
  EXPECT_EQ(m.values[0].unit, "deg");
  EXPECT_FALSE(m.values[0].limits);
  EXPECT_EQ(m.values[1].name, "X");
  EXPECT_EQ(m.values[1].unit, "mm");
  EXPECT_EQ(m.values[1].limits->upper, 300);
  EXPECT_EQ(m.dbc_path, "/machines/layout.dbc");
  ASSERT_EQ(m.axes.size(), 1u);
  EXPECT_EQ(m.axes[0].message, "X_AXIS");
  EXPECT_EQ(m.axes[0].signal, "X_ActualPosition");
  EXPECT_EQ(m.axes[0].scale, 2);
  EXPECT_EQ(m.axes[0].offset, -1);
}

TEST(MachineFile, AxisIsNormalisedAndDefaultsToX) {
  const Machine m =
      parse_machine(replaced(R"("axis": [0, 0, 1])", R"("axis": [0, 0, 5])"), "m.json", "");
  EXPECT_EQ(m.joints[0].axis, Eigen::Vector3d::UnitZ());
  const Machine d = parse_machine(replaced(R"(, "axis": [0, 0, 1])", ""), "m.json", "");
  EXPECT_EQ(d.joints[0].axis, Eigen::Vector3d::UnitX());
}

struct BadCase {
  const char* from;
  const char* to;
  const char* message;
};

TEST(MachineFile, EveryInvalidCaseNamesFilePathAndReason) {
  const BadCase cases[] = {
      {R"("type": "continuous")", R"("type": "rotary")",
       "m.json: joints[0].type: unknown joint type 'rotary' (expected fixed, revolute, continuous, "
       "prismatic, screw, cylindrical, planar, spherical or floating)"},
      {R"("parent": "base", "child": "spindle")", R"("child": "spindle")",
       "m.json: joints[0].parent: missing (required)"},
      {R"("parent": "x_slide", "child": "head")", R"("parent": "carriage", "child": "head")",
       "m.json: joints[2].parent: two root frames, 'base' and 'carriage': every frame but one must "
       "be some joint's child"},
      {R"("parent": "base", "child": "x_slide")", R"("parent": "tool", "child": "x_slide")",
       "m.json: joints[1].parent: joint 'X' is part of a cycle not connected to root 'base'"},
      {R"("name": "B")", R"("name": "X")", "m.json: joints[2].name: duplicate joint name 'X'"},
      {R"("child": "head")", R"("child": "spindle")",
       "m.json: joints[2].child: frame 'spindle' already has a parent joint 'C'"},
      {R"("axis": [0, 1, 0])", R"("axis": [0, 0, 0])",
       "m.json: joints[2].axis: axis has zero length"},
      {R"("upper": 300)", R"("upper": 1e999)",
       "m.json:9:40: invalid JSON: number overflow parsing '1e999' (not a finite number)"},
      {R"("reference_frame": "spindle")", R"("reference_frame": "chuck")",
       "m.json: reference_frame: unknown frame 'chuck' (frames: base, spindle, x_slide, head, "
       "tool)"},
      {R"("tool_frame": "tool")", R"("tool_frame": "drill")",
       "m.json: tool_frame: unknown frame 'drill' (frames: base, spindle, x_slide, head, tool)"},
      {R"("lower": -10, "upper": 300)", R"("lower": 300, "upper": -10)",
       "m.json: joints[1].limits: lower (300) is greater than upper (-10)"},
      {R"(,
     "limits": {"lower": -90, "upper": 90})",
       "",
       "m.json: joints[2].limits: missing (required for revolute joints; use continuous for none)"},
      {R"("format": "toolpose-machine/1")", R"("format": "toolpose-machine/2")",
       "m.json: format: unsupported format 'toolpose-machine/2' (expected toolpose-machine/1)"},
      {R"("axis": [0, 0, 1]})", R"("axis": [0, 0, 1], "orign": {}})",
       "m.json: joints[0].orign: unknown key (expected one of: name, type, parent, child, origin, "
       "axis, limits, pitch, dh, mimic)"},
      {R"("rpy": [0, -90, 0])", R"("rpy": [0, -90])",
       "m.json: joints[3].origin.rpy: expected an array of 3 numbers"},
      {R"("rpy": [0, -90, 0])", R"("rpy": [0, "-90", 0])",
       "m.json: joints[3].origin.rpy[1]: expected a number, got string"},
      {R"("axis": [0, 0, 1]})", R"("axis": [0, 0, 1], "limits": {"lower": 0, "upper": 1}})",
       "m.json: joints[0].limits: continuous joints have no limits (use type revolute)"},
      {R"("X": {"signal")", R"("W": {"signal")",
       "m.json: axes.W: no movable joint value 'W' (values: C, X, B)"},
      {R"("signal": "X_AXIS.X_ActualPosition")", R"("signal": "X_AXIS.")",
       "m.json: axes.X.signal: expected \"Signal\" or \"Message.Signal\", got 'X_AXIS.'"},
      {R"("can": {"dbc": "layout.dbc"},)", "",
       "m.json: can: missing: the axes are mapped to CAN signals, so can.dbc must name the DBC "
       "file"},
      {R"("name": "m",)", R"("name": "m")",
       "m.json:4:19: invalid JSON: syntax error while parsing "
       "object - unexpected string literal; expected '}'"},
      {R"("type": "revolute")", R"("type": "screw")",
       "m.json: joints[2].pitch: missing (required for screw joints: mm per 360 deg)"},
      {R"("type": "prismatic")", R"("type": "prismatic", "pitch": 2)",
       "m.json: joints[1].pitch: only screw joints have a pitch"},
      {R"("axis": [0, 0, 1]})", R"("dh": {"convention": "classic"}, "axis": [0, 0, 1]})",
       "m.json: joints[0].dh: give either dh or origin/axis, not both"},
  };
  for (const BadCase& c : cases) {
    EXPECT_EQ(error_of(replaced(c.from, c.to)), c.message) << c.from << " -> " << c.to;
  }
  EXPECT_EQ(error_of("[1, 2]"), "m.json: (document): expected an object, got array");
  EXPECT_EQ(error_of(R"({"format": "toolpose-machine/1", "name": "m", "joints": []})"),
            "m.json: joints: expected a non-empty array of joints");
}

TEST(MachineFile, UnreadableFileIsNamed) {
  try {
    load_machine_file("/nonexistent/machine.json");
    FAIL();
  } catch (const MachineFileError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/machine.json: cannot open machine file: no such file");
  }
}

TEST(MachineFile, EmbeddedDefaultIsTheContractMachine) {
  const Machine& m = default_machine();
  EXPECT_EQ(m.name, "mill-turn-xyc");
  EXPECT_EQ(m.source, "<embedded>");
  EXPECT_EQ(m.reference_frame, "spindle");
  EXPECT_EQ(m.tool_frame, "tool");
  ASSERT_EQ(m.values.size(), 3u);
  EXPECT_EQ(m.values[0].name, "C");
  EXPECT_EQ(m.values[1].name, "X");
  EXPECT_EQ(m.values[2].name, "Y");
  EXPECT_EQ(m.dbc, "mill-turn.dbc");
  ASSERT_EQ(m.axes.size(), 3u);
  EXPECT_EQ(m.axes[2].signal, "C_ActualPosition");
  // And the same file ships in examples/.
  const Machine file = load_machine_file(kExamples + "mill-turn-xyc.json");
  EXPECT_EQ(machine_to_json(file), machine_to_json(m));
}

TEST(MachineFile, ExampleMachinesLoad) {
  for (const char* name : {"mill-turn-xyc.json", "mill-turn-xyzbc.json", "arm-6r-dh.json"}) {
    EXPECT_NO_THROW(load_machine_file(kExamples + name)) << name;
  }
}

TEST(MachineFile, WrittenMachineReadsBackTheSame) {
  for (const char* name : {"mill-turn-xyzbc.json", "arm-6r-dh.json"}) {
    const Machine m = load_machine_file(kExamples + name);
    const std::string text = machine_to_json(m).dump(2);
    const Machine back = parse_machine(text, "rewritten.json", "");
    EXPECT_EQ(machine_to_json(back), machine_to_json(m)) << name;
  }
}

TEST(MachineFile, MultiValueJointsAreNamedByComponent) {
  const Machine m = parse_machine(R"({"format": "toolpose-machine/1", "name": "probe",
    "reference_frame": "world", "tool_frame": "tip", "joints": [
      {"name": "F", "type": "floating", "parent": "world", "child": "body"},
      {"name": "S", "type": "spherical", "parent": "body", "child": "wrist"},
      {"name": "P", "type": "planar", "parent": "wrist", "child": "plate", "axis": [0, 0, 1]},
      {"name": "Cy", "type": "cylindrical", "parent": "plate", "child": "tip"}]})",
                                  "probe.json", "");
  std::vector<std::string> names;
  for (const auto& v : m.values) names.push_back(v.name + "[" + v.unit + "]");
  EXPECT_EQ(names, (std::vector<std::string>{"F.x[mm]", "F.y[mm]", "F.z[mm]", "F.qw[]", "F.qx[]",
                                             "F.qy[]", "F.qz[]", "S.qw[]", "S.qx[]", "S.qy[]",
                                             "S.qz[]", "P.x[mm]", "P.y[mm]", "P.angle[deg]",
                                             "Cy.angle[deg]", "Cy.offset[mm]"}));
  EXPECT_EQ(m.model.value_count(), 16);
}

}  // namespace
}  // namespace toolpose::machine

namespace toolpose::machine {
namespace {

// The reader keeps its own copy of the source name: built from a temporary, it still names it
// (it once kept a reference that the temporary left dangling; ASan sees that).
TEST(JsonReader, KeepsItsSourceNameFromATemporary) {
  const JsonReader r(std::string("temporary-") + "name.json");
  try {
    r.fail("joints[0]", "reason");
    FAIL();
  } catch (const InputFileError& e) {
    EXPECT_STREQ(e.what(), "temporary-name.json: joints[0]: reason");
  }
}

TEST(MachineFile, AMachineFileMayTakeItsJointsFromAUrdf) {
  // docs/interface.md, "URDF": the machine file adds frames and the CAN layout.
  const std::string dir = std::string(TOOLPOSE_SOURCE_DIR) + "/tests/data/urdf";
  const Machine m = parse_machine(R"({"format": "toolpose-machine/1", "name": "lift",
      "urdf": "mobile.urdf", "reference_frame": "base_link", "tool_frame": "camera_link"})",
                                  "lift.json", dir);
  EXPECT_EQ(m.name, "lift");
  EXPECT_EQ(m.urdf, "mobile.urdf");
  EXPECT_EQ(m.model.frame_name(m.reference_index), "base_link");
  // Depth-first from the root link, siblings by joint name; metres and radians converted.
  std::vector<std::string> names;
  for (const auto& v : m.values) names.push_back(v.name);
  EXPECT_EQ(names, (std::vector<std::string>{"caster_swivel", "lift_joint", "head_pan",
                                             "wheel_left_joint", "wheel_right_joint"}));
  const JointValue& lift = m.values[1];
  EXPECT_EQ(lift.unit, "mm");
  ASSERT_TRUE(lift.limits);
  EXPECT_DOUBLE_EQ(lift.limits->upper, 850);
  EXPECT_NEAR(m.values[2].limits->upper, 2.5 * 180 / kinematics::kPi, 1e-12);
  EXPECT_TRUE(m.default_layout);  // no `can`: the default layout over its values
  EXPECT_EQ(m.axes[0].signal, "caster_swivel_ActualPosition");
}

TEST(MachineFile, MimicJointsFollowTheirMasterAndRoundTrip) {
  // Two leaf links: the tool frame is named, as --tool does.
  const Machine m = with_frames(
      load_machine_file(std::string(TOOLPOSE_SOURCE_DIR) + "/tests/data/urdf/gripper.urdf"), "",
      "left_tip");
  ASSERT_EQ(m.values.size(), 2u);  // wrist_roll, finger_joint1: the mimics take no value
  ASSERT_EQ(m.mimics.size(), 2u);
  std::vector<double> q(m.model.value_count());
  to_configuration(m, std::vector<double>{0, 20}, q);  // 20 mm
  const int finger2 = m.model.value_offset(*m.model.find_joint("finger_joint2"));
  const int knuckle = m.model.value_offset(*m.model.find_joint("knuckle"));
  EXPECT_DOUBLE_EQ(q[finger2], 20);
  EXPECT_NEAR(q[knuckle], 12.5 * 0.020 + 0.1, 1e-15);  // rad, from the URDF's SI mimic
  // The machine document keeps them, in interface units, and reads back the same.
  const std::string text = machine_to_json(m).dump();
  const Machine back = parse_machine(text, "back.json", {});
  std::vector<double> q2(back.model.value_count());
  to_configuration(back, std::vector<double>{0, 20}, q2);
  for (std::size_t k = 0; k < q.size(); ++k) EXPECT_NEAR(q2[k], q[k], 1e-12) << k;
}

TEST(MachineFile, MimicErrorsNameTheJoint) {
  const std::string base = R"({"format": "toolpose-machine/1", "name": "m",
      "reference_frame": "base", "tool_frame": "b", "joints": [
      {"name": "A", "type": "prismatic", "parent": "base", "child": "a", "limits": {"lower": 0, "upper": 1}},
      {"name": "B", "type": "prismatic", "parent": "a", "child": "b", "mimic": {"joint": "Q"}}]})";
  try {
    parse_machine(base, "m.json", {});
    FAIL() << "an unknown master must be refused";
  } catch (const MachineFileError& e) {
    EXPECT_STREQ(e.what(),
                 "m.json: joints[1].mimic: mimic joint 'Q' is not a joint of the machine");
  }
  std::string cycle = base;
  cycle.replace(cycle.find("\"limits\""), 0, R"("mimic": {"joint": "B"}, )");
  cycle.replace(cycle.find("\"Q\""), 3, "\"A\"");
  EXPECT_THROW(parse_machine(cycle, "m.json", {}), MachineFileError);
}

}  // namespace
}  // namespace toolpose::machine
