#include "decode_command.hpp"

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

}  // namespace
}  // namespace toolpose::tools
