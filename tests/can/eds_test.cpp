// The EDS/DCF reader (CiA 306) on drive descriptions laid out the way three vendors write them
// (examples/machines/drives/: a CANeds-style EDS, a commissioning tool's DCF with CRLF and
// lower-case hex, a configurator's EDS with blanks around '=' and octal numbers), on one that
// node-canopen wrote (tests/data/eds/), and on broken ones.
#include "toolpose/can/eds.hpp"

#include <string>

#include <gtest/gtest.h>

namespace toolpose::can {
namespace {

EdsFile example(const std::string& name) {
  return load_eds_file(std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/drives/" + name);
}

std::string error_of(std::string_view text, unsigned node = 1) {
  try {
    eds_tpdos(parse_eds(text, "drive.eds"), node);
  } catch (const EdsError& e) {
    return e.what();
  }
  return "";
}

TEST(EdsNumber, DecimalHexOctalAndNodeIdArithmetic) {
  EXPECT_EQ(eds_number("384", 1), 384);
  EXPECT_EQ(eds_number("0x180", 1), 0x180);
  EXPECT_EQ(eds_number("0X1a0", 1), 0x1A0);
  EXPECT_EQ(eds_number("010", 1), 8);  // a leading 0 is octal (CiA 306)
  EXPECT_EQ(eds_number("0", 1), 0);
  EXPECT_EQ(eds_number("-5", 1), -5);
  EXPECT_EQ(eds_number("$NODEID+0x180", 3), 0x183);
  EXPECT_EQ(eds_number("0x180 + $NodeId", 3), 0x183);
  EXPECT_EQ(eds_number("$NODEID", 7), 7);
  EXPECT_EQ(eds_number("$NODEID+0x80000280", 2), 0x80000282);
  EXPECT_EQ(eds_number("0x600-$NODEID", 1), 0x5FF);
  EXPECT_THROW(eds_number("", 1), std::invalid_argument);
  EXPECT_THROW(eds_number("0x", 1), std::invalid_argument);
  EXPECT_THROW(eds_number("08", 1), std::invalid_argument);
  EXPECT_THROW(eds_number("$NODEID+", 1), std::invalid_argument);
  EXPECT_THROW(eds_number("12 13", 1), std::invalid_argument);
  EXPECT_THROW(eds_number("0x1FFFFFFFFFFFFFFFFF", 1), std::invalid_argument);
}

TEST(EdsFile, SectionsAndEntriesAreCaseInsensitive) {
  const EdsFile eds = parse_eds(
      "\xEF\xBB\xBF; a comment\r\n[FileInfo]\r\nFileName = a.eds\r\n\r\n[1a00sub01]\r\n"
      "defaultvalue=0x60640020\r\n[2000SUBA]\r\nDataType=0x0003\r\n",
      "a.eds");
  ASSERT_TRUE(eds.sections.count("fileinfo"));
  EXPECT_EQ(eds.sections.at("fileinfo").find("filename")->value, "a.eds");
  EXPECT_EQ(eds.integer(0x1A00, 1, 1), 0x60640020);
  EXPECT_EQ(eds.data_type(0x2000, 10), 3);
  EXPECT_EQ(eds.find_object(0x1A00, 1)->name, "1a00sub01");
}

TEST(EdsFile, ParameterValueWinsOverDefaultValue) {
  const EdsFile eds = parse_eds("[1017]\nDefaultValue=0\nParameterValue=100\n", "d.dcf");
  EXPECT_EQ(eds.integer(0x1017, 0, 1), 100);
}

TEST(EdsTpdos, TheCanedsStyleXDrive) {
  const std::vector<Tpdo> pdos = eds_tpdos(example("x-drive.eds"), 1);
  // TPDO2–4 have bit 31 set in their COB-ID: not valid, left out.
  ASSERT_EQ(pdos.size(), 1u);
  EXPECT_EQ(pdos[0].number, 1u);
  EXPECT_EQ(pdos[0].cob_id, 0x181u);
  EXPECT_FALSE(pdos[0].extended);
  EXPECT_EQ(pdos[0].transmission_type, 1);
  ASSERT_EQ(pdos[0].mapping.size(), 2u);
  EXPECT_EQ(pdos[0].mapping[0].index, 0x6064);
  EXPECT_EQ(pdos[0].mapping[0].bits, 32);
  EXPECT_EQ(pdos[0].mapping[0].data_type, 0x0004);
  EXPECT_EQ(pdos[0].mapping[1].index, 0x6041);
  EXPECT_EQ(pdos[0].mapping[1].data_type, 0x0006);
  EXPECT_EQ(pdos[0].bits(), 48u);
}

TEST(EdsTpdos, TheCommissionedYDriveDcf) {
  const std::vector<Tpdo> pdos = eds_tpdos(example("y-drive.dcf"), 2);
  ASSERT_EQ(pdos.size(), 1u);
  // ParameterValue 1073742210 = 0x40000182: bit 30 (no RTR) is ignored.
  EXPECT_EQ(pdos[0].cob_id, 0x182u);
  EXPECT_EQ(pdos[0].transmission_type, 1);  // ParameterValue 0x01 over DefaultValue 0xff
  ASSERT_EQ(pdos[0].mapping.size(), 3u);    // ParameterValue 3 over DefaultValue 1
  EXPECT_EQ(pdos[0].mapping[0].index, 0x6041);
  EXPECT_TRUE(pdos[0].mapping[1].dummy);  // 0x00050008: 8 bits of UNSIGNED8 padding
  EXPECT_EQ(pdos[0].mapping[1].bits, 8);
  EXPECT_EQ(pdos[0].mapping[2].index, 0x6064);
  EXPECT_EQ(pdos[0].bits(), 56u);
}

TEST(EdsTpdos, TheConfiguratorStyleCDrive) {
  const std::vector<Tpdo> pdos = eds_tpdos(example("c-drive.eds"), 3);
  ASSERT_EQ(pdos.size(), 2u);
  EXPECT_EQ(pdos[0].cob_id, 0x183u);
  EXPECT_EQ(pdos[0].transmission_type, 1);  // "01", octal
  EXPECT_EQ(pdos[0].bits(), 64u);
  EXPECT_EQ(pdos[1].number, 2u);
  EXPECT_EQ(pdos[1].cob_id, 0x283u);
  ASSERT_EQ(pdos[1].mapping.size(), 3u);
  EXPECT_EQ(pdos[1].mapping[1].data_type, 0x0002);  // INTEGER8
  EXPECT_EQ(pdos[1].mapping[2].index, 0x2001);
  EXPECT_EQ(pdos[1].mapping[2].sub, 1);
  EXPECT_EQ(pdos[1].mapping[2].data_type, 0x0003);  // INTEGER16
}

TEST(EdsTpdos, ALargeNodeIdShiftsEveryNodeIdExpression) {
  const std::vector<Tpdo> pdos = eds_tpdos(example("x-drive.eds"), 0x7F);
  ASSERT_EQ(pdos.size(), 1u);
  EXPECT_EQ(pdos[0].cob_id, 0x1FFu);
}

// As node-canopen 6.2 writes a drive (tests/node/eds_oracle.js): decimal values, lower-case hex in
// section names ([1a00sub1]) and each mapping's sub 0 "Max sub-index" without a value.
TEST(EdsTpdos, AFileNodeCanopenWrote) {
  const EdsFile eds =
      load_eds_file(std::string(TOOLPOSE_SOURCE_DIR) + "/tests/data/eds/node-canopen-servo.eds");
  ASSERT_EQ(eds.find_object(0x1A00, 0)->find("defaultvalue"), nullptr);
  const std::vector<Tpdo> pdos = eds_tpdos(eds, 5);  // fixed COB-IDs: the node id changes none
  ASSERT_EQ(pdos.size(), 2u);
  EXPECT_EQ(pdos[0].cob_id, 0x181u);
  ASSERT_EQ(pdos[0].mapping.size(), 2u);  // sub 0 without a value: the sub-objects present
  EXPECT_EQ(pdos[0].mapping[0].index, 0x6064);
  EXPECT_EQ(pdos[0].mapping[1].index, 0x6041);
  EXPECT_EQ(pdos[1].cob_id, 0x281u);
  ASSERT_EQ(pdos[1].mapping.size(), 3u);
  EXPECT_EQ(pdos[1].mapping[2].index, 0x6077);
  EXPECT_EQ(pdos[1].mapping[2].data_type, 0x0003);  // INTEGER16
  EXPECT_EQ(pdos[1].bits(), 56u);
}

TEST(EdsTpdos, AMappingCountWithoutValueIsTheHighestSubObject) {
  const std::vector<Tpdo> pdos = eds_tpdos(
      parse_eds("[1800sub1]\nDefaultValue=0x181\n[1a00sub0]\nParameterName=Max sub-index\n"
                "[1a00sub1]\nDefaultValue=0x60640020\n[1a00sub2]\nDefaultValue=0x00050008\n"
                "[6064]\nDataType=0x0004\n",
                "drive.eds"),
      1);
  ASSERT_EQ(pdos.size(), 1u);
  ASSERT_EQ(pdos[0].mapping.size(), 2u);
  EXPECT_TRUE(pdos[0].mapping[1].dummy);
}

TEST(EdsFile, TheCommissionedNodeOfADcf) {
  EXPECT_EQ(commissioned_node(example("x-drive.eds")), std::nullopt);  // an EDS
  const auto y = commissioned_node(example("y-drive.dcf"));
  ASSERT_TRUE(y);
  EXPECT_EQ(y->id, 2u);
  EXPECT_GT(y->line, 0u);
  EXPECT_EQ(commissioned_node(parse_eds("[DeviceComissioning]\nNodeID=$NODEID\n", "t.dcf")),
            std::nullopt);  // a template
  EXPECT_EQ(commissioned_node(parse_eds("[DeviceComissioning]\nNodeID=0x10\n", "t.dcf"))->id, 16u);
  try {
    commissioned_node(parse_eds("[DeviceComissioning]\nNodeID=200\n", "t.dcf"));
    ADD_FAILURE() << "NodeID 200 accepted";
  } catch (const EdsError& e) {
    EXPECT_STREQ(e.what(), "t.dcf:2: [DeviceComissioning] NodeID is 200, not a node id 1-127");
  }
}

constexpr std::string_view kComm =
    "[1800sub1]\nDefaultValue=$NODEID+0x180\n[1800sub2]\nDefaultValue=1\n"
    "[6064]\nDataType=0x0004\n[6041]\nDataType=0x0006\n";

TEST(EdsErrors, NameTheFileTheSectionAndTheEntry) {
  const std::string comm(kComm);
  EXPECT_EQ(error_of(comm + "[1A00sub0]\nDefaultValue=2\n[1A00sub1]\nDefaultValue=0x60640020\n"),
            "drive.eds: [1A00sub2]: missing section (TPDO1 maps 2 entries)");
  EXPECT_EQ(error_of(comm + "[1A00sub0]\nDefaultValue=3\n[1A00sub1]\nDefaultValue=0x60640020\n"
                            "[1A00sub2]\nDefaultValue=0x60640020\n[1A00sub3]\n"
                            "DefaultValue=0x60410010\n"),
            "drive.eds: [1A00sub3]: the mapping reaches 80 bits: a PDO holds at most 64");
  EXPECT_EQ(error_of(comm + "[1A00sub0]\nDefaultValue=1\n[1A00sub1]\nDefaultValue=0x60770010\n"),
            "drive.eds: [6077]: missing section (a mapped object)");
  EXPECT_EQ(
      error_of(comm + "[1A00sub0]\nDefaultValue=1\n[1A00sub1]\nDefaultValue=0x10080008\n"
                      "[1008]\nDataType=0x0009\n"),
      "drive.eds: [1A00sub1]: maps 0x1008 of data type VISIBLE_STRING, which is not a basic type a "
      "PDO can carry");
  EXPECT_EQ(error_of(comm + "[1A00sub0]\nDefaultValue=1\n[1A00sub1]\nDefaultValue=0x60640010\n"),
            "drive.eds: [1A00sub1]: maps 0x6064 with 16 bits, but it is INTEGER32 (32 bits)");
  EXPECT_EQ(error_of(comm + "[1A00sub0]\nDefaultValue=1\n[1A00sub1]\nParameterName=x\n"),
            "drive.eds: [1A00sub1]: no ParameterValue or DefaultValue");
  EXPECT_EQ(error_of(comm + "[1A00sub0]\nDefaultValue=1\n[1A00sub1]\nDefaultValue=0x6064002G\n"),
            "drive.eds:12: [1A00sub1] DefaultValue: '0x6064002G' is not a number");
  EXPECT_EQ(error_of("[1800sub1]\nDefaultValue=0x181\n"),
            "drive.eds: [1A00]: missing section (the mapping of a valid TPDO)");
  EXPECT_EQ(error_of("[1A00sub0]\nDefaultValue=0\n"),
            "drive.eds: [1800sub1]: missing section (the COB-ID of a TPDO whose mapping is given)");
}

TEST(EdsErrors, TextErrorsNameTheLine) {
  auto parse_error = [](std::string_view text) {
    try {
      parse_eds(text, "bad.eds");
    } catch (const EdsError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(parse_error("[FileInfo]\nno equals sign\n"),
            "bad.eds:2: expected [Section], Key=Value or a ; comment");
  EXPECT_EQ(parse_error("Key=1\n"), "bad.eds:1: entry 'Key' before the first [section]");
  EXPECT_EQ(parse_error("[1A00sub1]\nDefaultValue=1\n[1a00SUB01]\n"),
            "bad.eds:3: [1a00SUB01] is the same object as [1A00sub1] on line 1");
  EXPECT_EQ(parse_error("[6064]\nDataType=4\ndatatype=4\n"),
            "bad.eds:3: [6064] datatype again (first on line 2)");
  EXPECT_EQ(parse_error("[FileInfo\n"), "bad.eds:1: section name without ']'");
  EXPECT_THROW(load_eds_file("/nonexistent/x.eds"), EdsError);
}

TEST(CanopenObjectName, RoundTrips) {
  EXPECT_EQ(canopen_object_name(0x6064, 0), "0x6064");
  EXPECT_EQ(canopen_object_name(0x2000, 1), "0x2000sub1");
  EXPECT_EQ(canopen_object_name(0x2000, 10), "0x2000subA");
  EXPECT_EQ(parse_canopen_object("0x6064"), (std::pair<std::uint16_t, std::uint8_t>{0x6064, 0}));
  EXPECT_EQ(parse_canopen_object("0x2000sub01"),
            (std::pair<std::uint16_t, std::uint8_t>{0x2000, 1}));
  EXPECT_EQ(parse_canopen_object("0x2000subA"),
            (std::pair<std::uint16_t, std::uint8_t>{0x2000, 10}));
  EXPECT_FALSE(parse_canopen_object("0x606"));
  EXPECT_FALSE(parse_canopen_object("position"));
  EXPECT_FALSE(parse_canopen_object("0x6064sub"));
}

}  // namespace
}  // namespace toolpose::can
