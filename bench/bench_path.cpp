// The frame → pose path piece by piece, for profiling (bench/run prints these beside the
// end-to-end comparisons): candump parsing, decoding and pose formation, pose JSON.

#include <benchmark/benchmark.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "toolpose/can/candump_file.hpp"
#include "toolpose/machine/axis_decoder.hpp"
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

const std::vector<can::CanFrame>& frames() {
  static const std::vector<can::CanFrame> all = [] {
    std::vector<can::CanFrame> out;
    can::CandumpFile file("circle.log", recording());
    can::CanFrame f;
    while (file.next(f) == can::CandumpFile::Event::frame) out.push_back(f);
    return out;
  }();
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

/// Frames through decoding, pose formation (per cycle) and the full pose.
void BM_PosePipeline(benchmark::State& bs) {
  const mach::MachineSetup setup = mach::load_setup("");
  const auto& input = frames();
  std::uint64_t poses = 0;
  for (auto _ : bs) {
    mach::PosePipeline pipeline(setup, mach::make_pipeline_options("cycle", 20));
    for (const auto& f : input)
      pipeline.on_frame(f, [&](const mach::Pose& p, const mach::LivePoseInfo&) {
        benchmark::DoNotOptimize(p);
        ++poses;
      });
  }
  bs.SetItemsProcessed(static_cast<std::int64_t>(bs.iterations() * input.size()));
  bs.counters["poses"] =
      benchmark::Counter(static_cast<double>(poses), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PosePipeline)->Unit(benchmark::kMicrosecond);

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

}  // namespace

BENCHMARK_MAIN();
