#include "toolpose/machine/axis_decoder.hpp"

#include <gtest/gtest.h>

#include "toolpose/machine/machine_file.hpp"

namespace toolpose::machine {
namespace {

can::Frame axis_frame(std::uint32_t id, std::int32_t counts, std::uint8_t length = 8) {
  can::Frame f;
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
  can::Frame remote = axis_frame(0x181, 0);
  remote.remote = true;
  EXPECT_EQ(d.decode(remote, out, n), FrameClass::unmapped);
  can::Frame extended = axis_frame(0x181, 0);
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
  EXPECT_EQ(error_of(m), "<embedded>: axes.Y.signal: no signal 'Nope' in the DBC");
  m = default_machine();
  m.axes[1].message = "X_AXIS";
  EXPECT_EQ(error_of(m), "<embedded>: axes.Y.signal: message 'X_AXIS' has no signal 'Y_ActualPosition'");
  m = default_machine();
  m.axes[1].message = "Q_AXIS";
  EXPECT_EQ(error_of(m), "<embedded>: axes.Y.signal: no message 'Q_AXIS' in the DBC");
  m = default_machine();
  m.axes.pop_back();
  EXPECT_EQ(error_of(m), "<embedded>: axes: joint 'C' has no CAN signal: every movable joint needs one");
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
    EXPECT_STREQ(e.what(), "<embedded>: axes.C.signal: signal 'Pos' is in messages 'A' and 'B': write it as Message.Signal");
  }
}

}  // namespace
}  // namespace toolpose::machine
