#include "decode_command.hpp"

#include <fstream>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace toolpose::tools {
namespace {

const std::string kData = std::string(TOOLPOSE_SOURCE_DIR) + "/tests/data/";

std::vector<nlohmann::json> decode(DecodeOptions o) {
  std::ostringstream out, err;
  EXPECT_EQ(run_decode(o, {out, err}), Exit::success);
  EXPECT_EQ(err.str(), "");
  std::vector<nlohmann::json> frames;
  std::istringstream lines(out.str());
  for (std::string line; std::getline(lines, line);) frames.push_back(nlohmann::json::parse(line));
  return frames;
}

// Values worked out by hand from the bytes of tests/data/mixed.log (see the comments there).
TEST(DecodeCommand, MotorolaSignedFloatAndMultiplexedSignals) {
  DecodeOptions o;
  o.file = kData + "mixed.log";
  o.dbc_path = kData + "mixed.dbc";
  const auto f = decode(o);
  ASSERT_EQ(f.size(), 4u);  // the unknown 0x7FF is left out without --all
  EXPECT_EQ(f[0]["message"], "ENGINE");
  EXPECT_EQ(f[0]["id"], 291);
  EXPECT_EQ(f[0]["extended"], false);
  EXPECT_EQ(f[0]["interface"], "can0");
  EXPECT_EQ(f[0]["timestamp_ns"], 1765000000000000000);
  EXPECT_EQ(f[0]["time"], "2025-12-06T05:46:40.000000Z");
  EXPECT_EQ(f[0]["signals"]["Speed"], 100.0);   // Intel unsigned, 0x2710 · 0.01
  EXPECT_EQ(f[0]["signals"]["Temp"], 41.5);     // Motorola signed 12 bit: 163 · 0.5 − 40
  EXPECT_EQ(f[0]["signals"]["Gear"], "Drive");  // value description
  EXPECT_EQ(f[1]["message"], "IMU");
  EXPECT_EQ(f[1]["extended"], true);
  EXPECT_EQ(f[1]["id"], 1024);
  EXPECT_EQ(f[1]["signals"]["YawRate"], -1.5);  // IEEE float, little endian
  EXPECT_EQ(f[1]["signals"]["Accel"], 10.0);    // IEEE float, big endian
  EXPECT_EQ(f[2]["message"], "DIAG");
  EXPECT_EQ(f[2]["signals"]["Page"], 1.0);
  EXPECT_EQ(f[2]["signals"]["Voltage"], 4.0);  // multiplexed by Page = 1
  EXPECT_FALSE(f[2]["signals"].contains("Current"));
  EXPECT_EQ(f[3]["signals"]["Current"], -10.0);  // Page = 2, signed
  EXPECT_FALSE(f[3]["signals"].contains("Voltage"));
}

TEST(DecodeCommand, AllIncludesUnknownIds) {
  DecodeOptions o;
  o.file = kData + "mixed.log";
  o.dbc_path = kData + "mixed.dbc";
  o.all = true;
  const auto f = decode(o);
  ASSERT_EQ(f.size(), 5u);
  EXPECT_TRUE(f[4]["message"].is_null());
  EXPECT_EQ(f[4]["id"], 0x7FF);
  EXPECT_TRUE(f[4]["signals"].empty());
}

TEST(DecodeCommand, DefaultIsTheMachineLayout) {
  DecodeOptions o;
  o.file = kData + "xyc-example.log";
  const auto f = decode(o);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0]["signals"]["X_ActualPosition"], 40.0);
  EXPECT_EQ(f[1]["signals"]["Y_ActualPosition"], 5.0);
  EXPECT_EQ(f[2]["signals"]["C_ActualPosition"], 90.0);
  EXPECT_EQ(f[2]["signals"]["C_Statusword"], "Operation enabled");
}

const std::string kDrives = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/drives/";

nlohmann::json check(DecodeOptions o) {
  o.check = true;
  const auto out = decode(std::move(o));
  EXPECT_EQ(out.size(), 1u);
  return out.empty() ? nlohmann::json() : out[0];
}

// --check on a CANopen machine lists what was read from each node's file.
TEST(DecodeCommand, CheckListsEveryNodesTpdos) {
  DecodeOptions o;
  o.machine_path = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/mill-turn-canopen.json";
  const nlohmann::json c = check(o);
  EXPECT_EQ(c["canopen"]["sync_cob_id"], 0x80);
  const auto& nodes = c["canopen"]["nodes"];
  ASSERT_EQ(nodes.size(), 3u);
  EXPECT_EQ(nodes[1]["id"], 2);
  EXPECT_EQ(nodes[1]["eds"], "drives/y-drive.dcf");
  const auto& y = nodes[1]["tpdos"][0];
  EXPECT_EQ(y["cob_id"], 0x182);
  EXPECT_EQ(y["transmission_type"], 1);
  EXPECT_EQ(y["mapping"],
            nlohmann::json::parse(R"([{"object":"0x6041","bits":16,"type":"UNSIGNED16"},
                                      {"object":null,"bits":8,"type":"UNSIGNED8"},
                                      {"object":"0x6064","bits":32,"type":"INTEGER32"}])"));
  EXPECT_EQ(nodes[2]["tpdos"][1]["mapping"][2]["object"], "0x2001sub1");
  // A DBC machine has no "canopen" member.
  EXPECT_FALSE(check(DecodeOptions{}).contains("canopen"));
}

TEST(DecodeCommand, OneDrivesFileTakesTheNodeOfADcfOrTheOneGiven) {
  DecodeOptions o;
  o.eds_path = kDrives + "y-drive.dcf";  // commissioned for node 2
  nlohmann::json c = check(o);
  EXPECT_EQ(c["dbc"], "<CANopen TPDOs>");
  EXPECT_EQ(c["canopen"]["nodes"][0]["id"], 2);
  EXPECT_EQ(c["canopen"]["nodes"][0]["tpdos"][0]["cob_id"], 0x182);
  o.eds_path = kDrives + "x-drive.eds";  // an EDS: node 1 unless given
  EXPECT_EQ(check(o)["canopen"]["nodes"][0]["tpdos"][0]["cob_id"], 0x181);
  o.node = 9;
  EXPECT_EQ(check(o)["canopen"]["nodes"][0]["tpdos"][0]["cob_id"], 0x189);
}

TEST(DecodeCommand, OneDrivesFileDecodesItsFrames) {
  const std::string log = ::testing::TempDir() + "drive2.log";
  {
    std::ofstream f(log);
    // TPDO1 of node 2: statusword 0x0637, a dummy byte, position −1000 (0xFFFFFC18).
    f << "(1.000000) can0 182#3706AA18FCFFFF\n(1.000100) can0 702#05\n";
  }
  DecodeOptions o;
  o.file = log;
  o.eds_path = kDrives + "y-drive.dcf";
  const auto f = decode(o);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0]["message"], "TPDO1");
  EXPECT_EQ(f[0]["node"], 2);
  EXPECT_EQ(f[0]["signals"], nlohmann::json::parse(R"({"0x6041":1591,"0x6064":-1000})"));
  EXPECT_EQ(f[1]["message"], "HEARTBEAT");
  EXPECT_EQ(f[1]["signals"]["state"], "operational");
}

TEST(DecodeCommand, OneDrivesFileRefusesAContradictingNodeAndASecondSource) {
  std::ostringstream out, err;
  DecodeOptions o;
  o.check = true;
  o.eds_path = kDrives + "y-drive.dcf";
  o.node = 3;
  try {
    run_decode(o, {out, err});
    ADD_FAILURE() << "node 3 accepted for a DCF of node 2";
  } catch (const std::exception& e) {
    EXPECT_EQ(std::string(e.what()),
              kDrives + "y-drive.dcf:27: [DeviceComissioning] NodeID is 2, but --node is 3");
  }
  o.node.reset();
  o.dbc_path = kData + "mixed.dbc";
  EXPECT_THROW(run_decode(o, {out, err}), UsageError);
  EXPECT_EQ(out.str(), "");
}

}  // namespace
}  // namespace toolpose::tools
