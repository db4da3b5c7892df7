// DBC files laid out the way other tools and vendors write them (tests/data/dbc-fixtures/):
// extended multiplexing, long names, wrapped node lists, a bare `m`, Vector's pseudo-message for
// independent signals, a missing last ';', Windows-1252 text, and layouts to warn about.
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "toolpose/can/dbc.hpp"
#include "toolpose/can/decode.hpp"

namespace toolpose::can {
namespace {

Database fixture(const std::string& name) {
  return load_dbc_file(std::string(TOOLPOSE_DBC_FIXTURES) + "/" + name);
}

// What decode_message gives: signal name → value (labels as their text).
std::map<std::string, double> decode(const Message& m, std::vector<std::uint8_t> bytes) {
  std::vector<SignalValue> out;
  EXPECT_EQ(decode_message(m, bytes, out), DecodeStatus::ok);
  std::map<std::string, double> values;
  for (const SignalValue& v : out) values[v.signal->name] = v.value;
  return values;
}

TEST(DbcFixtures, ExtendedMultiplexingSelectsByTheWholeChain) {
  const Database db = fixture("extended-mux.dbc");
  EXPECT_EQ(db.warnings, std::vector<std::string>{});
  const Message& m = *db.find_message(0x400, true);
  const Signal& group = *m.find_signal("Group");
  EXPECT_TRUE(group.selects);
  EXPECT_EQ(group.mux, MuxRole::multiplexed);  // m1M: a cascaded multiplexor
  EXPECT_EQ(m.signals[static_cast<std::size_t>(group.selector)].name, "Page");
  ASSERT_EQ(m.find_signal("Current")->selected_on.size(), 2u);
  EXPECT_EQ(m.find_signal("Current")->selected_on[1].high, 12);

  // Page 1 selects Group; Group 0 selects Temperature; Channel 0 (the second multiplexor) selects
  // ChannelGain.
  using V = std::map<std::string, double>;
  EXPECT_EQ(
      decode(m, {0x01, 0x00, 0x85, 0xFF, 0x00, 0x00, 0x07, 0x00}),
      (V{{"Page", 1}, {"Channel", 0}, {"Group", 0}, {"Temperature", -12.3}, {"ChannelGain", 3.5}}));
  // Group 11 lies in Current's second range 10-12.
  EXPECT_EQ(decode(m, {0x21, 0x0B, 0xD2, 0x04, 0x00, 0x00, 0x00, 0x00}),
            (V{{"Page", 1}, {"Channel", 2}, {"Group", 11}, {"Current", 12.34}}));
  // Page 3: AxisPosition; Group is not selected, so neither is anything below it.
  EXPECT_EQ(decode(m, {0x03, 0xFF, 0x80, 0x1A, 0x06, 0x00, 0x02, 0x00}),
            (V{{"Page", 3}, {"Channel", 0}, {"AxisPosition", 40.0}, {"ChannelGain", 1.0}}));
  // Page 6 is inside Voltage's range 5 - 7 (written with blanks).
  EXPECT_EQ(decode(m, {0x16, 0x00, 0xFC, 0x08, 0x00, 0x00, 0x00, 0x00}),
            (V{{"Page", 6}, {"Channel", 1}, {"Voltage", 230.0}}));
  EXPECT_EQ(decode(m, {0x14, 0x00, 0xFC, 0x08, 0x00, 0x00, 0x00, 0x00}),
            (V{{"Page", 4}, {"Channel", 1}}));
}

TEST(DbcFixtures, FieldHabits) {
  const Database db = fixture("field-habits.dbc");
  // A node list wrapped onto an indented line.
  EXPECT_EQ(db.nodes,
            (std::vector<std::string>{"Spindle_Drive_Controller_Main", "X_Axis_Servo_Drive_Left",
                                      "Y_Axis_Servo_Drive_Right", "Monitor"}));
  // Long names are the names; the short ones still find them.
  const Message* x = db.find_message(0x181, false);
  ASSERT_NE(x, nullptr);
  EXPECT_EQ(x->name, "X_AXIS_TPDO1_WITH_A_VERY_LONG_NAME_FROM_AUTOSAR");
  EXPECT_EQ(x->short_name, "X_AXIS_TPDO1_WITH_A");
  EXPECT_EQ(db.find_message("X_AXIS_TPDO1_WITH_A"), x);
  const Signal* pos = x->find_signal("X_ActPos_Incr_Meas");
  ASSERT_NE(pos, nullptr);
  EXPECT_EQ(pos->name, "X_ActualPosition_Incremental_Measuring_System");
  EXPECT_EQ(x->find_signal("X_ActualPosition_Incremental_Measuring_System"), pos);
  EXPECT_EQ(pos->comment, "Istposition (Weg) in µm × 10");
  EXPECT_EQ(decode(*x, {0x80, 0x1A, 0x06, 0x00, 0x37, 0x06, 0x00, 0x00}),
            (std::map<std::string, double>{{"X_ActualPosition_Incremental_Measuring_System", 40.0},
                                           {"X_Statusword", 1591}}));
  // A bare m is the multiplexor of a message without M.
  const Message& y = *db.find_message(0x182, false);
  EXPECT_EQ(y.multiplexor, 0);
  EXPECT_EQ(decode(y, {0x01, 0xD0, 0x07, 0x00, 0x00, 0x00, 0x00, 0x00}),
            (std::map<std::string, double>{{"Mode", 1}, {"Y_Position", 0.2}}));
  EXPECT_EQ(*y.signals[0].label_for(2), "Current");  // from the VAL_ that ends the file without ';'
  // Vector's pseudo-message for independent signals loads, and no frame id can match it.
  const Message* independent = db.find_message("VECTOR__INDEPENDENT_SIG_MSG");
  ASSERT_NE(independent, nullptr);
  EXPECT_EQ(independent->id, 0x40000000u);
  EXPECT_GT(independent->id, 0x1FFFFFFFu);
  EXPECT_EQ(db.warnings, (std::vector<std::string>{"37:30: the file ends without the last ';'"}));
}

TEST(DbcFixtures, Windows1252TextBecomesUtf8) {
  const Database db = fixture("windows-1252.dbc");
  const Signal& s = db.messages.at(0).signals.at(0);
  EXPECT_EQ(s.comment, "Istwert der Längsachse (Schlüssel € 5)");
  EXPECT_EQ(s.values.at(0).label, "Nullpunkt – Referenz");
  EXPECT_EQ(db.warnings,
            (std::vector<std::string>{"1:1: the text is not UTF-8: read as Windows-1252"}));
  bool converted = true;
  EXPECT_EQ(dbc_text_as_utf8("\xEF\xBB\xBFVERSION \"ä\"", converted), "VERSION \"ä\"");
  EXPECT_FALSE(converted);
  EXPECT_EQ(dbc_text_as_utf8("\xE4\x81", converted), "ä\xC2\x81");  // undefined 0x81 keeps U+0081
  EXPECT_TRUE(converted);
}

TEST(DbcFixtures, OverlapsAndOverrunsAreWarned) {
  const Database db = fixture("overlaps.dbc");
  EXPECT_EQ(db.warnings,
            (std::vector<std::string>{
                "7:6: signals 'Speed' and 'Torque' of message 'Status' share bits",
                "8:6: signal 'Tail' reaches byte 4 of message 'Status', which is 4 bytes long",
                "9:6: signal 'Mux' reaches byte 7 of message 'Status', which is 4 bytes long",
                "10:6: signal 'A' reaches byte 5 of message 'Status', which is 4 bytes long",
                "11:6: signal 'B' reaches byte 5 of message 'Status', which is 4 bytes long"}));
}

}  // namespace
}  // namespace toolpose::can
