// The frame → pose path piece by piece, for profiling (bench/run prints these beside the
// end-to-end comparisons): candump parsing, decoding and pose formation, pose JSON.

#include <benchmark/benchmark.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "toolpose/can/candump_file.hpp"
#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_assembler.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/machine/pose_pipeline.hpp"

namespace {

namespace can = toolpose::can;
namespace mach = toolpose::machine;

const std::string& recording() {
  static const std::string text = [] {
    std::ifstream in(TOOLPOSE_SOURCE_DIR "/examples/recordings/circle.log");
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }();
  return text;
}

// The frames of a recording's text (read in place).
std::vector<can::CanFrame> frames_of(const std::string& name, const std::string& text) {
  std::vector<can::CanFrame> out;
  can::CandumpFile file(name, text);
  can::CanFrame f;
  while (file.next(f) == can::CandumpFile::Event::frame) out.push_back(f);
  return out;
}

const std::vector<can::CanFrame>& frames() {
  static const std::vector<can::CanFrame> all = frames_of("circle.log", recording());
  return all;
}

/// Lines of the demo recording through the candump parser (in memory, no IO).
void BM_CandumpParse(benchmark::State& bs) {
  const std::string& text = recording();
  std::uint64_t lines = 0;
  for (auto _ : bs) {
    can::CandumpFile file("circle.log", text);
    can::CanFrame f;
    while (file.next(f) == can::CandumpFile::Event::frame) benchmark::DoNotOptimize(f);
    lines += file.counts().lines;
  }
  bs.SetItemsProcessed(static_cast<std::int64_t>(lines));
  bs.SetBytesProcessed(static_cast<std::int64_t>(bs.iterations() * text.size()));
}
BENCHMARK(BM_CandumpParse)->Unit(benchmark::kMicrosecond);

// One pass of `input` through a new pipeline; returns the poses formed.
std::uint64_t run_pipeline(const mach::MachineSetup& setup,
                           const std::vector<can::CanFrame>& input) {
  std::uint64_t poses = 0;
  mach::PosePipeline pipeline(setup, mach::make_pipeline_options("cycle", 20));
  for (const auto& f : input)
    pipeline.on_frame(f, [&](const mach::Pose& p, const mach::LivePoseInfo&) {
      benchmark::DoNotOptimize(p);
      ++poses;
    });
  return poses;
}

/// Frames through decoding, pose formation (per cycle) and the full pose.
void BM_PosePipeline(benchmark::State& bs) {
  const mach::MachineSetup setup = mach::load_setup("");
  const auto& input = frames();
  std::uint64_t poses = 0;
  for (auto _ : bs) poses += run_pipeline(setup, input);
  bs.SetItemsProcessed(static_cast<std::int64_t>(bs.iterations() * input.size()));
  bs.counters["poses"] =
      benchmark::Counter(static_cast<double>(poses), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PosePipeline)->Unit(benchmark::kMicrosecond);

/// Pose formation alone (PoseAssembler, cycle mode) over 300 000 frames of three drives at
/// 1 kHz: bursty (80 µs apart, up to 60 µs of jitter: phase-locked) or spread evenly over the
/// period (never locked: the silence is looked for at every frame).
void BM_PoseFormation(benchmark::State& bs) {
  const bool bursty = bs.range(0) == 0;
  std::vector<std::int64_t> times;
  std::uint32_t seed = 12345u;
  for (int k = 0; k < 100'000; ++k) {
    for (int axis = 0; axis < 3; ++axis) {
      seed = seed * 1664525u + 1013904223u;  // a fixed linear congruential sequence
      const std::int64_t jitter = bursty ? static_cast<std::int64_t>(seed >> 8) % 60'000 : 0;
      times.push_back(std::int64_t{k} * 1'000'000 + (bursty ? axis * 80'000 : axis * 333'333) +
                      jitter);
    }
  }
  std::uint64_t poses = 0;
  for (auto _ : bs) {
    mach::PoseAssembler a(3, {});
    auto on_pose = [&](const mach::FormedPose& p) { benchmark::DoNotOptimize(p.sequence); };
    for (std::size_t i = 0; i < times.size(); ++i) {
      const mach::AxisSample s{static_cast<int>(i % 3), 1.0, false};
      a.add_frame(times[i], std::span<const mach::AxisSample>(&s, 1), on_pose);
    }
    poses += a.poses();
  }
  bs.SetItemsProcessed(static_cast<std::int64_t>(bs.iterations() * times.size()));
  bs.counters["poses"] =
      benchmark::Counter(static_cast<double>(poses) / static_cast<double>(bs.iterations()));
}
BENCHMARK(BM_PoseFormation)->ArgName("even")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

/// The pose object written into a reused buffer (what GET /api/v1/pose and the
/// stream send).
void BM_LivePoseJson(benchmark::State& bs) {
  const mach::MachineSetup setup = mach::load_setup("");
  mach::Pose pose;
  mach::LivePoseInfo info;
  mach::PosePipeline pipeline(setup, mach::make_pipeline_options("cycle", 20));
  for (const auto& f : frames())
    pipeline.on_frame(f, [&](const mach::Pose& p, const mach::LivePoseInfo& i) {
      pose = p;
      info = i;
    });
  std::string out;
  for (auto _ : bs) {
    out.clear();
    mach::append_live_pose_json(out, *setup.machine, pose, info);
    benchmark::DoNotOptimize(out.data());
  }
  bs.SetBytesProcessed(static_cast<std::int64_t>(bs.iterations() * out.size()));
}
BENCHMARK(BM_LivePoseJson);

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The 5-axis example over its recording with tool changes (docs/interface.md, "Tools"):
/// tools:1 is the machine as shipped (the tip a floating joint the active tool sets, the tool
/// number a state the pipeline tracks); tools:0 the same machine with its tool 1 as a fixed
/// joint (what it was before tools), the tool frames unmapped. The difference per pose is what
/// tools cost.
void BM_FiveAxisPipeline(benchmark::State& bs) {
  const std::string dir = TOOLPOSE_SOURCE_DIR "/examples/machines/";
  mach::MachineSetup setup = mach::load_setup(dir + "mill-turn-5axis.json");
  if (bs.range(0) == 0) {
    std::string text = read_file(dir + "mill-turn-5axis.json");
    const std::string mount = R"("child": "tool_mount",
     "origin": {"xyz": [0, 0, 0], "rpy": [180, 0, 0]}})";
    text.replace(text.find(mount), mount.size(),
                 R"("child": "tool_tip", "origin": {"xyz": [0, 0, -95.5], "rpy": [180, 0, 0]}})");
    text.erase(text.find(",\n  \"tools\""), std::string::npos);
    text += "\n}\n";
    setup.machine = std::make_shared<const mach::Machine>(mach::parse_machine(text, "fixed", dir));
    setup.decoder = std::make_shared<const mach::AxisDecoder>(*setup.machine, *setup.dbc);
  }
  const std::vector<can::CanFrame> input = frames_of(
      "tool-change.log",
      read_file(TOOLPOSE_SOURCE_DIR "/examples/recordings/mill-turn-5axis-tool-change.log"));
  std::uint64_t poses = 0;
  for (auto _ : bs) poses += run_pipeline(setup, input);
  bs.SetItemsProcessed(static_cast<std::int64_t>(poses));  // items: poses
  bs.counters["ns_per_pose"] = benchmark::Counter(
      static_cast<double>(poses), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FiveAxisPipeline)->ArgName("tools")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
