#include "toolpose/can/dbc.hpp"

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>

namespace toolpose::can {
namespace {

const char* kDbc = R"(VERSION "1.2"

NS_ :
	NS_DESC_
	CM_
	BA_DEF_
	SIG_VALTYPE_

BS_: 500 : 12,34

BU_: ECU DASH  GATEWAY

BO_ 291 ENGINE: 8 ECU
 SG_ Speed : 0|16@1+ (0.01,0) [0|655.35] "km/h"  DASH,GATEWAY
 SG_ Temp : 23|12@0- (0.5,-40) [-40|100] "degC" DASH
 SG_ Mode M : 56|4@1+ (1,0) [0|0] "" DASH
 SG_ Torque m1 : 32|16@1- (0.1,0) [0|0] "Nm" DASH
 SG_ Pressure m2 : 32|16@1+ (1,0) [0|0] "kPa" DASH
 SG_ Gain m1M : 48|8@1+ (1,0) [0|0] "" DASH

BO_ 2147484672 EXT_MSG: 8 GATEWAY
 SG_ Ratio : 0|32@1- (1,0) [0|0] "" ECU
 SG_ Precise : 0|64@1- (1,0) [0|0] "" ECU

BO_TX_BU_ 291 : ECU,GATEWAY;

CM_ "The whole database";
CM_ BU_ ECU "Engine control unit";
CM_ BO_ 291 "Engine status, 10 ms";
CM_ SG_ 291 Speed "Vehicle speed
over two lines";
BA_DEF_ BO_  "GenMsgCycleTime" INT 0 65535;
BA_DEF_  "BusType" STRING ;
BA_DEF_DEF_  "GenMsgCycleTime" 100;
BA_DEF_DEF_  "BusType" "CAN";
BA_ "BusType" "CAN FD";
BA_ "GenMsgCycleTime" BO_ 291 10;
BA_ "SigInit" SG_ 291 Speed 5;
VAL_TABLE_ OnOff 1 "On" 0 "Off" ;
VAL_ 291 Mode 2 "Pressure" 1 "Torque" 0 "Idle" ;
SIG_VALTYPE_ 2147484672 Ratio : 1;
SIG_VALTYPE_ 2147484672 Precise : 2;
SG_MUL_VAL_ 291 Gain Mode 1-1;
)";

TEST(Dbc, ParsesEveryPart) {
  const Database db = parse_dbc(kDbc, "test.dbc");
  EXPECT_EQ(db.version, "1.2");
  EXPECT_EQ(db.nodes, (std::vector<std::string>{"ECU", "DASH", "GATEWAY"}));
  EXPECT_EQ(db.comment, "The whole database");
  EXPECT_EQ(db.node_comments.at("ECU"), "Engine control unit");
  ASSERT_EQ(db.messages.size(), 2u);

  const Message& m = db.messages[0];
  EXPECT_EQ(m.id, 291u);
  EXPECT_FALSE(m.extended);
  EXPECT_EQ(m.name, "ENGINE");
  EXPECT_EQ(m.size, 8u);
  EXPECT_EQ(m.transmitter, "ECU");
  EXPECT_EQ(m.comment, "Engine status, 10 ms");
  EXPECT_EQ(m.attributes.at("GenMsgCycleTime"), "10");
  ASSERT_EQ(m.signals.size(), 6u);

  const Signal& speed = m.signals[0];
  EXPECT_EQ(speed.name, "Speed");
  EXPECT_EQ(speed.start_bit, 0);
  EXPECT_EQ(speed.length, 16);
  EXPECT_EQ(speed.byte_order, ByteOrder::intel);
  EXPECT_EQ(speed.value_type, ValueType::unsigned_integer);
  EXPECT_EQ(speed.factor, 0.01);
  EXPECT_EQ(speed.maximum, 655.35);
  EXPECT_EQ(speed.unit, "km/h");
  EXPECT_EQ(speed.receivers, (std::vector<std::string>{"DASH", "GATEWAY"}));
  EXPECT_EQ(speed.comment, "Vehicle speed\nover two lines");
  EXPECT_EQ(speed.attributes.at("SigInit"), "5");

  const Signal& temp = m.signals[1];
  EXPECT_EQ(temp.byte_order, ByteOrder::motorola);
  EXPECT_EQ(temp.value_type, ValueType::signed_integer);
  EXPECT_EQ(temp.offset, -40);
  EXPECT_EQ(temp.required_bytes, 4);  // bits 23..16, then 31..28

  EXPECT_EQ(m.multiplexor, 2);
  EXPECT_EQ(m.signals[2].mux, MuxRole::multiplexor);
  ASSERT_EQ(m.signals[2].values.size(), 3u);
  EXPECT_EQ(*m.signals[2].label_for(1), "Torque");
  EXPECT_EQ(m.signals[2].label_for(7), nullptr);
  EXPECT_EQ(m.signals[3].mux, MuxRole::multiplexed);
  EXPECT_EQ(m.signals[3].mux_value, 1);
  EXPECT_EQ(m.signals[4].mux_value, 2);
  EXPECT_EQ(m.signals[5].mux, MuxRole::multiplexed);  // m1M: multiplexed by Mode = 1

  const Message& ext = db.messages[1];
  EXPECT_TRUE(ext.extended);
  EXPECT_EQ(ext.id, 0x400u);
  EXPECT_EQ(ext.signals[0].value_type, ValueType::float32);
  EXPECT_EQ(ext.signals[1].value_type, ValueType::float64);
  EXPECT_EQ(db.find_message(0x400, true), &ext);
  EXPECT_EQ(db.find_message(0x400, false), nullptr);
  EXPECT_EQ(db.find_message("ENGINE"), &m);

  EXPECT_EQ(db.value_tables.at("OnOff").size(), 2u);
  ASSERT_EQ(db.attribute_definitions.size(), 2u);
  EXPECT_EQ(db.attribute_definitions[0].object, "BO_");
  EXPECT_EQ(db.attribute_definitions[0].type, "INT 0 65535");
  EXPECT_EQ(db.attribute_definitions[0].default_value, "100");
  EXPECT_EQ(db.attributes.at("BusType"), "CAN FD");
}

std::string error_of(const std::string& text) {
  try {
    parse_dbc(text, "bad.dbc");
  } catch (const DbcError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(Dbc, ErrorsGiveLineAndColumn) {
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ S : 0|8@2+ (1,0) [0|0] \"\" X\n"),
            "bad.dbc:2:14: expected the byte order 0 (Motorola) or 1 (Intel), got '2'");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ S : 0|0@1+ (1,0) [0|0] \"\" X\n"),
            "bad.dbc:2:12: signal length must be 1 to 64 bits");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ S : 0|65@1+ (1,0) [0|0] \"\" X\n"),
            "bad.dbc:2:12: the signal length '65' is out of range");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ S : 0|8@1* (1,0) [0|0] \"\" X\n"),
            "bad.dbc:2:15: expected '+' (unsigned) or '-' (signed), got '*'");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (1,0 [0|0] \"\" X\n"),
            "bad.dbc:2:22: expected ')', got '['");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (1,0) [0|0] \"unterminated X\n"),
            "bad.dbc:2:29: unterminated string");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ S m1 : 0|8@1+ (1,0) [0|0] \"\" X\n"),
            "bad.dbc:2:6: signal 'S' of message 'M' is multiplexed but the message has no "
            "multiplexor (M)");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\nBO_ 1 N: 8 X\n"), "bad.dbc:2:5: message id 1 is defined twice");
  EXPECT_EQ(error_of("FOO_ 1;\n"), "bad.dbc:1:1: unknown keyword 'FOO_'");
  EXPECT_EQ(error_of("  SG_ S : 0|8@1+ (1,0) [0|0] \"\" X\n"),
            "bad.dbc:1:3: SG_ outside a message (no BO_ before it)");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ F : 0|16@1+ (1,0) [0|0] \"\" X\nSIG_VALTYPE_ 1 F : 1;\n"),
            "bad.dbc:3:20: float signal 'F' must be 32 bits long");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ S : 500|32@1+ (1,0) [0|0] \"\" X\n"),
            "bad.dbc:2:10: signal 'S' does not fit in 64 bytes");
  EXPECT_EQ(error_of("BO_ 4294967296 M: 8 X\n"),
            "bad.dbc:1:5: a message id '4294967296' is out of range");
  // A file cut off where the meaning is not clear (a value without its description).
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\nVAL_ 1 S 0 \"a\" 1\n"),
            "bad.dbc:3:1: expected a value description string, got end of file");
}

TEST(Dbc, AmbiguousFilesAreRefused) {
  EXPECT_EQ(
      error_of(
          "BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" X\n SG_ S : 8|8@1+ (1,0) [0|0] \"\" X\n"),
      "bad.dbc:3:6: message 'M' has two signals named 'S'");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ A M : 0|4@1+ (1,0) [0|0] \"\" X\n SG_ B M : 4|4@1+ (1,0) "
                     "[0|0] \"\" X\n"
                     " SG_ S m1 : 8|8@1+ (1,0) [0|0] \"\" X\n"),
            "bad.dbc:4:6: signal 'S' of message 'M' is multiplexed, the message has several "
            "multiplexors, "
            "and no SG_MUL_VAL_ says which selects it");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ A M : 0|4@1+ (1,0) [0|0] \"\" X\n SG_ B m : 4|4@1+ (1,0) "
                     "[0|0] \"\" X\n"),
            "bad.dbc:3:6: signal 'B' of message 'M' has a bare 'm' but the message has a "
            "multiplexor (M) already");
  EXPECT_EQ(
      error_of("BO_ 1 M: 8 X\n SG_ A m1M : 0|4@1+ (1,0) [0|0] \"\" X\n SG_ B m2M : 4|4@1+ (1,0) "
               "[0|0] \"\" X\n"
               "SG_MUL_VAL_ 1 A B 1-1;\nSG_MUL_VAL_ 1 B A 2-2;\n"),
      "bad.dbc:2:6: signal 'A' of message 'M': its multiplexors select each other in a cycle");
  EXPECT_EQ(error_of("BO_ 1 M: 8 X\n SG_ A M : 0|4@1+ (1,0) [0|0] \"\" X\n SG_ B m1 : 4|4@1+ (1,0) "
                     "[0|0] \"\" X\n"
                     "SG_MUL_VAL_ 1 B A 5-2;\n"),
            "bad.dbc:4:19: multiplexor range ends before it starts");
}

TEST(Dbc, ExtendedMultiplexingOfUnknownThingsIsAWarning) {
  const Database db = parse_dbc(
      "BO_ 1 M: 8 X\n SG_ A M : 0|4@1+ (1,0) [0|0] \"\" X\n"
      "SG_MUL_VAL_ 1 Nope A 1-1;\nSG_MUL_VAL_ 9 B A 1-1;\n",
      "w.dbc");
  EXPECT_EQ(db.warnings, (std::vector<std::string>{
                             "3:13: SG_MUL_VAL_ for unknown signal 'Nope' of message 'M' ignored",
                             "4:13: SG_MUL_VAL_ for unknown message id 9 ignored"}));
}

TEST(Dbc, ReferencesToUndefinedThingsAreWarnings) {
  const Database db = parse_dbc(
      "BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" X\n"
      "VAL_ 7 S 1 \"a\" ;\nCM_ SG_ 1 Nope \"x\";\n",
      "w.dbc");
  EXPECT_EQ(db.warnings, (std::vector<std::string>{
                             "3:6: value descriptions for unknown message id 7 ignored",
                             "4:9: comment for unknown signal 'Nope' of message 'M' ignored"}));
}

TEST(Dbc, DefaultLayoutIsTheContractTable) {
  const Database& db = default_dbc();
  const std::uint32_t ids[] = {0x181, 0x182, 0x183};
  const char* names[] = {"X_ActualPosition", "Y_ActualPosition", "C_ActualPosition"};
  const char* units[] = {"mm", "mm", "deg"};
  for (int i = 0; i < 3; ++i) {
    const Message* m = db.find_message(ids[i], false);
    ASSERT_NE(m, nullptr);
    EXPECT_EQ(m->size, 8u);
    const Signal* s = m->find_signal(names[i]);
    ASSERT_NE(s, nullptr);
    EXPECT_EQ(s->start_bit, 0);
    EXPECT_EQ(s->length, 32);
    EXPECT_EQ(s->byte_order, ByteOrder::intel);
    EXPECT_EQ(s->value_type, ValueType::signed_integer);
    EXPECT_EQ(s->factor, 0.0001);
    EXPECT_EQ(s->unit, units[i]);
  }
}

// Every real-world file of the corpus loads, with as many messages as it has BO_ lines.
TEST(Dbc, LoadsTheRealWorldCorpus) {
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(TOOLPOSE_DBC_CORPUS)) {
    if (entry.path().extension() != ".dbc") continue;
    ++files;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    const std::string s = text.str();
    std::size_t expected = 0, signals = 0;
    std::istringstream lines(s);
    for (std::string line; std::getline(lines, line);) {
      const std::string trimmed = line.substr(std::min(line.find_first_not_of(" \t"), line.size()));
      if (trimmed.rfind("BO_ ", 0) == 0) ++expected;
      if (trimmed.rfind("SG_ ", 0) == 0) ++signals;
    }
    try {
      const Database db = parse_dbc(s, entry.path().filename().string());
      EXPECT_EQ(db.messages.size(), expected) << entry.path();
      std::size_t got = 0;
      for (const Message& m : db.messages) got += m.signals.size();
      EXPECT_EQ(got, signals) << entry.path();
    } catch (const DbcError& e) {
      ADD_FAILURE() << e.what();
    }
  }
  EXPECT_EQ(files, 24);
}

TEST(Dbc, CorpusSpotChecks) {
  const Database prius =
      load_dbc_file(std::string(TOOLPOSE_DBC_CORPUS) + "/toyota_prius_2010_pt.dbc");
  const Signal* fr = prius.find_message("WHEEL_SPEEDS")->find_signal("WHEEL_SPEED_FR");
  ASSERT_NE(fr, nullptr);
  EXPECT_EQ(fr->start_bit, 7);
  EXPECT_EQ(fr->length, 16);
  EXPECT_EQ(fr->byte_order, ByteOrder::motorola);
  EXPECT_EQ(fr->factor, 0.0062);
  EXPECT_EQ(fr->offset, -67.67);
  EXPECT_EQ(fr->unit, "mph");
}

}  // namespace
}  // namespace toolpose::can
