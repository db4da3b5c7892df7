// The data path's clocks: the cycle timeout of a live source is judged on the source's clock —
// the frames' own stamps, extrapolated by the steady clock — even when the stamps are hardware
// times nowhere near the wall clock.
#include "toolpose/service/data_path.hpp"

#include <gtest/gtest.h>

namespace toolpose::service {
namespace {

can::CanFrame axis_frame(std::uint32_t id, std::int64_t t_ns) {
  can::CanFrame f;
  f.id = id;
  f.length = 8;
  f.timestamp_ns = t_ns;
  return f;
}

TEST(DataPath, CycleTimeoutIsJudgedOnTheSourcesClock) {
  const machine::MachineSetup setup = machine::load_setup("");
  Telemetry telemetry(100, setup.machine->values.size());
  DataPath data(setup, machine::make_pipeline_options("cycle", 20), telemetry, 1.0);
  int announced = 0;
  telemetry.add_pose_listener([&] {
    ++announced;
    telemetry.poses_taken(0);
  });
  const std::int64_t t0 = 1'000'000'000'000;  // a hardware clock: 1000 s since the card started
  const can::CanFrame first[] = {axis_frame(0x181, t0), axis_frame(0x182, t0 + 120'000),
                                 axis_frame(0x183, t0 + 240'000)};
  data.on_frames(first);
  EXPECT_EQ(telemetry.counters.poses.load(), 1u);
  EXPECT_EQ(announced, 1);
  EXPECT_FALSE(data.cycle_deadline_steady_ns());  // every axis reported: no cycle open

  const can::CanFrame x_only[] = {
      axis_frame(0x181, t0 + 1'000'000)};  // Y and C send only on change
  data.on_frames(x_only);
  const auto deadline = data.cycle_deadline_steady_ns();
  ASSERT_TRUE(deadline);
  EXPECT_EQ(data.source_clock_ns(*deadline),
            t0 + 21'000'000);  // 20 ms after the cycle's first report
  data.tick(*deadline - 1'000'000);
  EXPECT_EQ(telemetry.counters.poses.load(), 1u);  // 1 ms early on the source's clock: still open
  data.tick(*deadline);
  EXPECT_EQ(telemetry.counters.poses.load(), 2u);
  EXPECT_EQ(announced, 2);
  EXPECT_FALSE(data.cycle_deadline_steady_ns());
}

}  // namespace
}  // namespace toolpose::service
