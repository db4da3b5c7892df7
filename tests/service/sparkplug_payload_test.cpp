// Sparkplug B payloads and the device's metrics (docs/interface.md, "Sparkplug B"): bytes checked
// against protobuf's wire format worked out by hand from the specification's field numbers, a
// round trip of every value type, rebirth commands, ids, and the metric table of each example
// machine. The service test decodes the live messages with Eclipse Tahu's codec.
#include "toolpose/service/sparkplug.hpp"

#include <gtest/gtest.h>

#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/machine/pose_pipeline.hpp"

#ifndef TOOLPOSE_SOURCE_DIR
#define TOOLPOSE_SOURCE_DIR "."
#endif

namespace toolpose::service {
namespace {

std::string hex(const std::string& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned char c : bytes) {
    out += digits[c >> 4];
    out += digits[c & 15];
  }
  return out;
}

SparkplugMetric metric(std::string name, SparkplugType type, SparkplugValue v) {
  SparkplugMetric m;
  m.name = std::move(name);
  m.type = type;
  m.value = std::move(v);
  return m;
}

TEST(SparkplugPayload, NdeathBytesAreTheWireFormatOfTheSpecificationsFields) {
  SparkplugPayload p;
  p.timestamp_ms = 1;
  p.metrics.push_back(metric("bdSeq", SparkplugType::int64, std::int64_t{0}));
  // Payload.timestamp (1, varint) = 1; Payload.metrics (2, bytes) of 11: Metric.name (1) "bdSeq",
  // Metric.datatype (4) = 4 (Int64), Metric.long_value (11, varint) = 0. No seq (3).
  EXPECT_EQ(hex(encode_sparkplug(p)),
            "0801120b0a056264536571200458"
            "00");
}

TEST(SparkplugPayload, DdataByAliasCarriesNoNameButTheTypeTimestampAndIsNull) {
  SparkplugPayload p;
  p.timestamp_ms = 2;
  p.seq = 255;
  p.with_names = false;
  SparkplugMetric m = metric("Axes/X/Position", SparkplugType::dbl, std::monostate{});
  m.alias = 3;
  m.timestamp_ms = 1000;
  m.unit = "mm";
  p.metrics.push_back(m);
  // metrics: alias (2) = 3, timestamp (3) = 1000 (e8 07), datatype (4) = 10, is_null (7) = 1;
  // seq (3) = 255 (ff 01). No name, no properties in DDATA.
  EXPECT_EQ(hex(encode_sparkplug(p)),
            "080212091003"
            "18e807"
            "200a"
            "3801"
            "18ff01");
}

TEST(SparkplugPayload, EveryValueTypeRoundTrips) {
  SparkplugPayload p;
  p.timestamp_ms = 1797510343952;
  p.seq = 7;
  p.metrics = {metric("d", SparkplugType::dbl, -12.345678901234567),
               metric("b", SparkplugType::boolean, true),
               metric("i64", SparkplugType::int64, std::int64_t{-5}),
               metric("u64", SparkplugType::uint64, std::uint64_t{18446744073709551615ull}),
               metric("i32", SparkplugType::int32, std::int32_t{-7}),
               metric("s", SparkplugType::string, std::string("OPERATION_ENABLED")),
               metric("null", SparkplugType::dbl, std::monostate{})};
  p.metrics[0].unit = "mm";
  const auto back = decode_sparkplug(encode_sparkplug(p));
  ASSERT_TRUE(back);
  EXPECT_EQ(back->timestamp_ms, p.timestamp_ms);
  EXPECT_EQ(back->seq, 7u);
  ASSERT_EQ(back->metrics.size(), 7u);
  EXPECT_EQ(std::get<double>(*back->metrics[0].value), -12.345678901234567);
  EXPECT_EQ(back->metrics[0].type, SparkplugType::dbl);
  EXPECT_EQ(std::get<bool>(*back->metrics[1].value), true);
  // Int64 travels as its two's complement in the unsigned long_value.
  EXPECT_EQ(static_cast<std::int64_t>(std::get<std::uint64_t>(*back->metrics[2].value)), -5);
  EXPECT_EQ(std::get<std::uint64_t>(*back->metrics[3].value), 18446744073709551615ull);
  EXPECT_EQ(std::get<std::int32_t>(*back->metrics[4].value), -7);
  EXPECT_EQ(std::get<std::string>(*back->metrics[5].value), "OPERATION_ENABLED");
  EXPECT_TRUE(std::holds_alternative<std::monostate>(*back->metrics[6].value));
}

TEST(SparkplugPayload, WhatIsNoPayloadIsRefused) {
  EXPECT_FALSE(decode_sparkplug("\xff\xff\xff"));
  EXPECT_FALSE(decode_sparkplug("\x12\x05\x0a"));  // a metric longer than the bytes
  EXPECT_TRUE(decode_sparkplug(""));               // the empty payload is a payload
}

TEST(SparkplugPayload, RebirthIsNodeControlRebirthTrueByNameOrAlias) {
  SparkplugPayload c;
  c.metrics.push_back(metric("Node Control/Rebirth", SparkplugType::boolean, true));
  EXPECT_TRUE(asks_rebirth(c));
  c.metrics[0].value = false;
  EXPECT_FALSE(asks_rebirth(c));
  SparkplugPayload by_alias;
  SparkplugMetric m;
  m.alias = 9;
  m.value = true;
  by_alias.metrics.push_back(m);
  EXPECT_FALSE(asks_rebirth(by_alias));
  EXPECT_TRUE(asks_rebirth(by_alias, 9));
  // Tahu's encoding of the command (sparkplug-payload 1.0.3, encodePayload).
  const auto tahu = decode_sparkplug(
      std::string("\x08\x01\x12\x1a\x0a\x14Node Control/Rebirth\x20\x0b\x70\x01", 30));
  ASSERT_TRUE(tahu);
  EXPECT_TRUE(asks_rebirth(*tahu));
}

TEST(SparkplugIds, CharactersOutsideTheSetBecomeUnderscores) {
  EXPECT_EQ(sparkplug_id("mill-turn_xyc7"), "mill-turn_xyc7");
  EXPECT_EQ(sparkplug_id("cell 4/+#.x"), "cell_4____x");
  EXPECT_EQ(sparkplug_id(""), "_");
}

std::vector<std::string> names(const std::vector<SparkplugMetric>& metrics) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < metrics.size(); ++i) {
    EXPECT_EQ(metrics[i].alias, i + 1);
    out.push_back(metrics[i].name);
  }
  return out;
}

TEST(SparkplugMetrics, TheDefaultMachinesTable) {
  const machine::MachineSetup setup = machine::load_setup("");
  const auto metrics = sparkplug_device_metrics(*setup.machine, nullptr);
  EXPECT_EQ(names(metrics),
            (std::vector<std::string>{
                "Axes/C/Position", "Axes/C/Stale", "Axes/X/Position", "Axes/X/Stale",
                "Axes/Y/Position", "Axes/Y/Stale", "Tool/Position/X", "Tool/Position/Y",
                "Tool/Position/Z", "Tool/Orientation/A", "Tool/Orientation/B", "Tool/Orientation/C",
                "Tool/Feed", "Pose/Sequence", "Pose/Valid", "Pose/SkewNs", "Source/State"}));
  EXPECT_EQ(metrics[0].unit, "deg");
  EXPECT_EQ(metrics[2].unit, "mm");
  EXPECT_EQ(metrics[12].unit, "mm/min");
  EXPECT_EQ(metrics[13].type, SparkplugType::uint64);
  EXPECT_EQ(metrics[15].type, SparkplugType::int64);
}

TEST(SparkplugMetrics, ToolsAddTheNumberAndCanopenAxesTheirDriveState) {
  const machine::MachineSetup tools =
      machine::load_setup(TOOLPOSE_SOURCE_DIR "/examples/machines/mill-turn-5axis.json");
  const auto with_tools = sparkplug_device_metrics(*tools.machine, nullptr);
  EXPECT_EQ(with_tools.back().name, "Tool/Number");
  EXPECT_EQ(with_tools.back().type, SparkplugType::int32);
  const machine::MachineSetup canopen =
      machine::load_setup(TOOLPOSE_SOURCE_DIR "/examples/machines/mill-turn-canopen.json");
  const auto layout = machine::drive_layout_of(canopen);
  ASSERT_TRUE(layout);
  const auto metrics = sparkplug_device_metrics(*canopen.machine, layout.get());
  std::size_t drive_states = 0;
  for (const auto& m : metrics) {
    if (m.name.size() > 11 && m.name.substr(m.name.size() - 11) == "/DriveState") {
      ++drive_states;
      EXPECT_EQ(m.type, SparkplugType::string);
    }
  }
  EXPECT_EQ(drive_states, 3u);
}

}  // namespace
}  // namespace toolpose::service
