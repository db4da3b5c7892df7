// The drives of a CANopen machine as the bus shows them, through the whole pose path: the
// example machine (examples/machines/mill-turn-canopen.json: three CiA 402 drives from their
// EDS/DCF files) fed frames written byte by byte.
#include "toolpose/machine/drive_monitor.hpp"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/machine/pose_pipeline.hpp"

namespace toolpose::machine {
namespace {

constexpr std::int64_t kMs = 1'000'000;

can::CanFrame frame(std::uint32_t id, std::int64_t t, std::vector<std::uint8_t> bytes) {
  can::CanFrame f;
  f.id = id;
  f.timestamp_ns = t;
  f.length = static_cast<std::uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data.begin());
  return f;
}

std::vector<std::uint8_t> le32(std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  return {static_cast<std::uint8_t>(u), static_cast<std::uint8_t>(u >> 8),
          static_cast<std::uint8_t>(u >> 16), static_cast<std::uint8_t>(u >> 24)};
}

// The example's PDOs: X (node 1) 0x6064 then 0x6041; Y (node 2) 0x6041, a dummy byte, 0x6064;
// C (node 3) 0x6064 then 0x606C, and TPDO2 0x6041, 0x6061, 0x2001sub1.
can::CanFrame x_pdo(std::int64_t t, std::int32_t inc, std::uint16_t sw = 0x0237) {
  auto b = le32(inc);
  b.push_back(static_cast<std::uint8_t>(sw));
  b.push_back(static_cast<std::uint8_t>(sw >> 8));
  return frame(0x181, t, b);
}
can::CanFrame y_pdo(std::int64_t t, std::int32_t inc, std::uint16_t sw = 0x0237) {
  std::vector<std::uint8_t> b = {static_cast<std::uint8_t>(sw), static_cast<std::uint8_t>(sw >> 8),
                                 0xAA};
  for (auto v : le32(inc)) b.push_back(v);
  return frame(0x182, t, b);
}
can::CanFrame c_pdo(std::int64_t t, std::int32_t inc) {
  auto b = le32(inc);
  for (auto v : le32(0)) b.push_back(v);
  return frame(0x183, t, b);
}

class CanopenPath : public ::testing::Test {
 protected:
  CanopenPath()
      : setup_(load_setup(std::string(TOOLPOSE_SOURCE_DIR) +
                          "/examples/machines/mill-turn-canopen.json")),
        pipeline_(setup_, make_pipeline_options("", 20)) {}

  void feed(const can::CanFrame& f) {
    pipeline_.on_frame(f, [&](const Pose& p, const LivePoseInfo& info) {
      poses_.push_back(p);
      infos_.push_back(info);
      json_.emplace_back();
      append_live_pose_json(json_.back(), *setup_.machine, p, info);
    });
  }
  // One period: SYNC at t, then the three axes' PDOs (values in mm/deg).
  void period(std::int64_t t, double x, double y, double c, bool with_y = true) {
    feed(frame(0x080, t, {}));
    feed(x_pdo(t + 100'000, static_cast<std::int32_t>(std::lround(x * 10000))));
    if (with_y) feed(y_pdo(t + 200'000, static_cast<std::int32_t>(std::lround(y * 10000))));
    feed(c_pdo(t + 300'000, static_cast<std::int32_t>(std::lround(c * 10000))));
  }
  void heartbeats(std::int64_t t, std::uint8_t state = 0x05) {
    for (std::uint32_t n = 1; n <= 3; ++n) feed(frame(0x700 + n, t, {state}));
  }
  const DriveSample& node(unsigned id) const {
    return pipeline_.drives()->nodes()[static_cast<std::size_t>(pipeline_.drives()->index_of(id))];
  }

  MachineSetup setup_;
  PosePipeline pipeline_;
  std::vector<Pose> poses_;
  std::vector<LivePoseInfo> infos_;
  std::vector<std::string> json_;
};

TEST_F(CanopenPath, PosesOnSyncCarryTheDrives) {
  heartbeats(0);
  period(1 * kMs, 40, 5, 90);
  ASSERT_EQ(poses_.size(), 1u);
  EXPECT_EQ(infos_[0].time_ns, 1 * kMs);
  EXPECT_EQ(infos_[0].skew_ns, 0);
  EXPECT_EQ(poses_[0].values, (std::vector<double>{90, 40, 5}));  // C, X, Y: exact
  EXPECT_NEAR(poses_[0].T_reference_tool.p.x(), 5, 1e-12);
  EXPECT_NEAR(poses_[0].T_reference_tool.p.y(), -40, 1e-12);
  const std::string& j = json_[0];
  EXPECT_NE(
      j.find("\"X\":{\"value\":40.0,\"unit\":\"mm\",\"time\":\"1970-01-01T00:00:00.001000Z\""),
      std::string::npos)
      << j;
  EXPECT_NE(j.find("\"drive\":{\"node\":1,\"nmt\":\"operational\",\"heartbeat_age_ms\":1.0,"
                   "\"state\":\"operation_enabled\",\"statusword\":\"0x0237\",\"emcy\":null}"),
            std::string::npos)
      << j;
  // C's statusword is in its TPDO2, which this test does not send: no state yet.
  EXPECT_NE(j.find("\"node\":3,\"nmt\":\"operational\",\"heartbeat_age_ms\":1.0,\"state\":null,"
                   "\"statusword\":null"),
            std::string::npos)
      << j;
}

TEST_F(CanopenPath, AMissingPdoIsFormedAtTheNextSyncAndCounted) {
  heartbeats(0);
  period(1 * kMs, 1, 2, 3);
  period(2 * kMs, 4, 5, 6, /*with_y=*/false);
  period(3 * kMs, 7, 8, 9);
  ASSERT_EQ(poses_.size(), 3u);
  EXPECT_EQ(infos_[1].time_ns, 2 * kMs);
  EXPECT_EQ(poses_[1].values, (std::vector<double>{6, 4, 2}));
  EXPECT_EQ(infos_[1].skew_ns, 1 * kMs);
  EXPECT_EQ(pipeline_.assembler().sync_counts().incomplete, 1u);
  EXPECT_EQ(pipeline_.counters().sync_frames, 3u);
}

TEST_F(CanopenPath, EmcyThenResetAndTheFaultState) {
  heartbeats(0);
  period(1 * kMs, 1, 2, 3);
  feed(frame(0x082, 1 * kMs + 500'000, {0x05, 0x73, 0x01, 0, 0, 0, 0, 0}));
  feed(frame(0x080, 2 * kMs, {}));
  feed(x_pdo(2 * kMs + 100'000, 10000));
  feed(y_pdo(2 * kMs + 200'000, 20000, 0x0218));  // Y in fault
  feed(c_pdo(2 * kMs + 300'000, 30000));
  EXPECT_TRUE(node(2).emcy_active);
  EXPECT_EQ(node(2).emcy_code, 0x7305);
  EXPECT_TRUE(node(2).trouble());
  EXPECT_NE(json_.back().find("\"node\":2,\"nmt\":\"operational\",\"heartbeat_age_ms\":2.0,"
                              "\"state\":\"fault\",\"statusword\":\"0x0218\",\"emcy\":{\"code\":"
                              "\"0x7305\",\"register\":\"0x01\",\"time\":"
                              "\"1970-01-01T00:00:00.001500Z\"}}"),
            std::string::npos)
      << json_.back();
  // The fault is cleared (fault reset), then the error reset EMCY (code 0x0000).
  feed(frame(0x082, 2 * kMs + 500'000, {0, 0, 0, 0, 0, 0, 0, 0}));
  period(3 * kMs, 1, 2, 3);
  EXPECT_FALSE(node(2).emcy_active);
  EXPECT_FALSE(node(2).trouble());
  EXPECT_NE(json_.back().find("\"node\":2,\"nmt\":\"operational\",\"heartbeat_age_ms\":3.0,"
                              "\"state\":\"operation_enabled\",\"statusword\":\"0x0237\","
                              "\"emcy\":null}"),
            std::string::npos);
  EXPECT_EQ(pipeline_.drives()->emcy_counts()[1], 2u);
  EXPECT_EQ(pipeline_.drives()->counters().emcy_frames, 2u);
}

TEST_F(CanopenPath, AHeartbeatThatStopsMakesTheAxisStaleUntilItResumes) {
  heartbeats(0);
  for (int k = 1; k <= 400; ++k) {
    if (k % 100 == 0) {  // nodes 1 and 3 keep their heartbeat; node 2 (Y) has stopped
      feed(frame(0x701, k * kMs, {0x05}));
      feed(frame(0x703, k * kMs, {0x05}));
    }
    period(k * kMs + 10, 1, 2, 3);
  }
  // The example's timeout is 300 ms: Y turns stale after 300 ms without a heartbeat.
  EXPECT_FALSE(infos_[298].samples[2].stale);  // 299 ms after its last heartbeat
  EXPECT_TRUE(infos_[301].samples[2].stale);
  EXPECT_FALSE(infos_[301].samples[1].stale);
  EXPECT_NE(json_[301].find("\"valid\":false"), std::string::npos);
  feed(frame(0x702, 401 * kMs, {0x05}));  // it resumes
  period(402 * kMs, 1, 2, 3);
  EXPECT_FALSE(infos_.back().samples[2].stale);
  EXPECT_NE(json_.back().find("\"valid\":true"), std::string::npos);
}

TEST_F(CanopenPath, BootUpAndNmtCommandsSetTheNmtState) {
  heartbeats(0, 0x00);  // boot-up
  EXPECT_EQ(node(1).nmt, can::NmtState::boot_up);
  feed(frame(0x000, 1 * kMs, {0x01, 0x00}));  // start all
  EXPECT_EQ(node(3).nmt, can::NmtState::operational);
  feed(frame(0x000, 2 * kMs, {0x02, 0x02}));  // stop node 2
  EXPECT_EQ(node(2).nmt, can::NmtState::stopped);
  EXPECT_EQ(node(1).nmt, can::NmtState::operational);
  EXPECT_TRUE(node(2).trouble());
  feed(frame(0x702, 3 * kMs, {0x04}));  // its heartbeat confirms
  EXPECT_EQ(node(2).nmt, can::NmtState::stopped);
  // A node that boots up again has lost its emergency and statusword.
  feed(frame(0x081, 4 * kMs, {0x10, 0x81, 0x11, 0, 0, 0, 0, 0}));
  feed(x_pdo(4 * kMs, 0, 0x0218));
  EXPECT_TRUE(node(1).emcy_active);
  feed(frame(0x701, 5 * kMs, {0x00}));
  EXPECT_FALSE(node(1).emcy_active);
  EXPECT_FALSE(node(1).has_statusword);
  EXPECT_EQ(pipeline_.drives()->counters().nmt_frames, 2u);
}

TEST_F(CanopenPath, ProtocolFramesOfTheWrongLengthAreCounted) {
  feed(frame(0x081, 0, {0x05, 0x73}));  // EMCY needs 8 bytes
  feed(frame(0x701, 0, {}));            // heartbeat needs 1
  feed(frame(0x000, 0, {0x01}));        // NMT needs 2
  EXPECT_EQ(pipeline_.drives()->counters().malformed_frames, 3u);
  EXPECT_FALSE(node(1).emcy_active);
  EXPECT_EQ(pipeline_.counters().unmapped, 3u);  // every frame is counted
}

TEST(DriveSample, HeartbeatAge) {
  DriveSample d;
  EXPECT_TRUE(std::isnan(d.heartbeat_age_ms(5 * kMs)));
  EXPECT_FALSE(d.heartbeat_lost(1000 * kMs, 300));  // never seen: not lost (NMT unknown)
  d.heartbeat_ns = 1 * kMs;
  EXPECT_EQ(d.heartbeat_age_ms(3 * kMs), 2.0);
  EXPECT_EQ(d.heartbeat_age_ms(0), 0.0);  // not from the future
  EXPECT_TRUE(d.heartbeat_lost(302 * kMs, 300));
  EXPECT_FALSE(d.heartbeat_lost(301 * kMs, 300));
}

}  // namespace
}  // namespace toolpose::machine
