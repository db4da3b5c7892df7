#include "toolpose/machine/axis_decoder.hpp"

#include <gtest/gtest.h>

#include "toolpose/machine/machine_file.hpp"

namespace toolpose::machine {
namespace {

can::CanFrame axis_frame(std::uint32_t id, std::int32_t counts, std::uint8_t length = 8) {
  can::CanFrame f;
  f.id = id;
  f.length = length;
  const auto u = static_cast<std::uint32_t>(counts);
  for (int i = 0; i < 4; ++i) f.data[i] = static_cast<std::uint8_t>(u >> (8 * i));
  f.data[4] = 0x27;
  return f;
}

TEST(AxisDecoder, DefaultMachineDecodesTheContractLayout) {
  const MachineSetup s = load_setup("");
  const AxisDecoder d(*s.machine, *s.dbc);
  std::array<AxisSample, kMaxSamplesPerFrame> out;
  std::size_t n = 0;
  EXPECT_EQ(d.decode(axis_frame(0x181, 400000), out, n), FrameClass::decoded);  // X = 40 mm
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(s.machine->values[out[0].axis].name, "X");
  EXPECT_DOUBLE_EQ(out[0].value, 40.0);
  EXPECT_EQ(d.decode(axis_frame(0x183, -900000), out, n), FrameClass::decoded);  // C = −90°
  EXPECT_EQ(s.machine->values[out[0].axis].name, "C");
  EXPECT_DOUBLE_EQ(out[0].value, -90.0);
  EXPECT_EQ(d.decode(axis_frame(0x184, 1), out, n), FrameClass::unmapped);
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(d.decode(axis_frame(0x182, 1, 3), out, n), FrameClass::decode_error);
  EXPECT_EQ(n, 0u);
  can::CanFrame remote = axis_frame(0x181, 0);
  remote.remote = true;
  EXPECT_EQ(d.decode(remote, out, n), FrameClass::unmapped);
  can::CanFrame extended = axis_frame(0x181, 0);
  extended.extended = true;
  EXPECT_EQ(d.decode(extended, out, n), FrameClass::unmapped);
  ASSERT_EQ(d.mapped_ids().size(), 3u);
  EXPECT_EQ(d.mapped_ids()[0].id, 0x181u);
}

TEST(AxisDecoder, ScaleAndOffsetApply) {
  Machine m = default_machine();
  m.axes[0].scale = -2;  // X
  m.axes[0].offset = 5;
  const AxisDecoder d(m, can::default_dbc());
  std::array<AxisSample, kMaxSamplesPerFrame> out;
  std::size_t n = 0;
  d.decode(axis_frame(0x181, 10000), out, n);  // 1 mm
  EXPECT_DOUBLE_EQ(out[0].value, 3.0);
}

std::string error_of(Machine m) {
  try {
    AxisDecoder d(m, can::default_dbc());
  } catch (const InputFileError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(AxisDecoder, BadMappingsNameTheAxis) {
  Machine m = default_machine();
  m.axes[1].signal = "Nope";
  EXPECT_EQ(error_of(m),
            "<embedded>: axes.Y.signal: no signal 'Nope' in the DBC "
            "(closest: X_Statusword, Y_Statusword, C_Statusword)");
  m.axes[1].signal = "Y_ActualPositon";  // a typo
  EXPECT_EQ(error_of(m),
            "<embedded>: axes.Y.signal: no signal 'Y_ActualPositon' in the DBC "
            "(closest: Y_ActualPosition, X_ActualPosition, C_ActualPosition)");
  m = default_machine();
  m.axes[1].message = "X_AXIS";
  EXPECT_EQ(error_of(m),
            "<embedded>: axes.Y.signal: message 'X_AXIS' has no signal 'Y_ActualPosition' "
            "(closest: Y_ActualPosition, X_ActualPosition, C_ActualPosition)");
  m = default_machine();
  m.axes[1].message = "Q_AXIS";
  EXPECT_EQ(error_of(m), "<embedded>: axes.Y.signal: no message 'Q_AXIS' in the DBC");
  m = default_machine();
  m.axes.pop_back();
  EXPECT_EQ(error_of(m),
            "<embedded>: axes: joint 'C' has no CAN signal: every movable joint needs one");
}

TEST(AxisDecoder, AmbiguousBareSignalNameIsRefused) {
  const can::Database db = can::parse_dbc(R"(BO_ 1 A: 8 X
 SG_ Pos : 0|32@1- (1,0) [0|0] "" X
BO_ 2 B: 8 X
 SG_ Pos : 0|32@1- (1,0) [0|0] "" X
)",
                                          "two.dbc");
  Machine m = default_machine();
  m.axes[2].signal = "Pos";  // C, the first movable joint
  try {
    AxisDecoder d(m, db);
    FAIL();
  } catch (const InputFileError& e) {
    EXPECT_STREQ(e.what(),
                 "<embedded>: axes.C.signal: signal 'Pos' is in messages 'A' and 'B': write it as "
                 "Message.Signal");
  }
}

// A machine with X and C bound to signals of this DBC text, the scale given or not.
std::string unit_error(const std::string& x_unit, const std::string& c_unit, bool scale_given,
                       std::vector<std::string>* warnings = nullptr) {
  const can::Database db =
      can::parse_dbc("BO_ 385 X_AXIS: 8 D\n SG_ X_Pos : 0|32@1- (1,0) [0|0] \"" + x_unit +
                         "\" D\nBO_ 386 Y_AXIS: 8 D\n SG_ Y_Pos : 0|32@1- (1,0) [0|0] \"mm\" D\n"
                         "BO_ 387 C_AXIS: 8 D\n SG_ C_Pos : 0|32@1- (1,0) [0|0] \"" +
                         c_unit + "\" D\n",
                     "units.dbc");
  Machine m = default_machine();
  for (AxisMapping& a : m.axes) {
    a.signal = a.joint + "_Pos";
    a.scale_given = scale_given;
  }
  try {
    AxisDecoder d(m, db);
    if (warnings) *warnings = d.warnings();
  } catch (const InputFileError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(AxisDecoder, UnitsThatDoNotMatchNeedAScale) {
  EXPECT_EQ(unit_error("um", "deg", false),
            "<embedded>: axes.X: signal X_Pos is in um, joint X in mm: give \"scale\": 0.001");
  EXPECT_EQ(unit_error("µm", "deg", false),
            "<embedded>: axes.X: signal X_Pos is in µm, joint X in mm: give \"scale\": 0.001");
  EXPECT_EQ(unit_error("in", "deg", false),
            "<embedded>: axes.X: signal X_Pos is in in, joint X in mm: give \"scale\": 25.4");
  EXPECT_EQ(unit_error("mm", "rad", false),
            "<embedded>: axes.C: signal C_Pos is in rad, joint C in deg: give \"scale\": "
            "57.29577951308232");
  EXPECT_EQ(unit_error("mm", "mrad", false),
            "<embedded>: axes.C: signal C_Pos is in mrad, joint C in deg: give \"scale\": "
            "0.057295779513082325");
  EXPECT_EQ(unit_error("mm", "rev", false),
            "<embedded>: axes.C: signal C_Pos is in rev, joint C in deg: give \"scale\": 360");
  EXPECT_EQ(
      unit_error("mm", "mm", false),
      "<embedded>: axes.C: signal C_Pos is in mm, joint C in deg: a length cannot drive an angle; "
      "give \"scale\" if the DBC's unit is wrong");
  // The same unit in other spellings, no unit at all, or a scale given: accepted.
  EXPECT_EQ(unit_error("MM", "°", false), "(accepted)");
  EXPECT_EQ(unit_error("", "Deg", false), "(accepted)");
  EXPECT_EQ(unit_error("um", "rad", true), "(accepted)");
}

TEST(AxisDecoder, UnitsThatAreNeitherLengthNorAngleAreWarnings) {
  std::vector<std::string> w;
  EXPECT_EQ(unit_error("%", "rpm", false, &w), "(accepted)");
  EXPECT_EQ(w, (std::vector<std::string>{"axes.C: signal C_Pos is in 'rpm', which is neither a "
                                         "length nor an angle (joint C is in deg)",
                                         "axes.X: signal X_Pos is in '%', which is neither a "
                                         "length nor an angle (joint X is in mm)"}));
}

TEST(AxisDecoder, TwoJointsOnOneSignalAreRefused) {
  Machine m = default_machine();
  m.axes[1].signal = "X_ActualPosition";  // Y
  EXPECT_EQ(error_of(m),
            "<embedded>: axes.Y.signal: signal X_ActualPosition is bound to joint X already: "
            "two joints cannot be bound to one signal");
}

}  // namespace
}  // namespace toolpose::machine
