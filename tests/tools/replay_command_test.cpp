#include "replay_command.hpp"

#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <zlib.h>
#include <nlohmann/json.hpp>

namespace toolpose::tools {
namespace {

const std::string kData = std::string(TOOLPOSE_SOURCE_DIR) + "/tests/data/";

struct ReplayRun {
  Exit exit;
  std::string out;
  std::string err;
};

ReplayRun replay(ReplayOptions o) {
  std::ostringstream out, err;
  o.progress = false;
  const Exit e = run_replay(o, {out, err});
  return {e, out.str(), err.str()};
}

std::string temp_file(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(ReplayCommand, ContractExampleFromThreeFrames) {
  ReplayOptions o;
  o.file = kData + "xyc-example.log";
  const ReplayRun r = replay(o);
  ASSERT_EQ(r.exit, Exit::success);
  const auto pose = nlohmann::json::parse(r.out);
  EXPECT_EQ(pose["sequence"], 1);
  EXPECT_EQ(pose["time"], "2025-12-06T05:46:40.000125Z");
  EXPECT_EQ(pose["timestamp_ns"], 1765000000000125000);
  EXPECT_EQ(pose["position"].dump(), "[5.0,-40.0,0.0]");
  EXPECT_EQ(pose["rotation_matrix"].dump(), "[[0.0,1.0,0.0],[0.0,0.0,1.0],[1.0,0.0,0.0]]");
  EXPECT_EQ(pose["quaternion"].dump(), "[0.5,-0.5,-0.5,-0.5]");
  EXPECT_EQ(pose["tool_axis"].dump(), "[0.0,1.0,0.0]");
  EXPECT_EQ(pose["skew_ns"], 125000);
  EXPECT_EQ(pose["joints"]["X"]["value"], 40.0);
  EXPECT_EQ(pose["joints"]["X"]["time"], "2025-12-06T05:46:40.000000Z");
  EXPECT_EQ(pose["joints"]["X"]["age_ms"], 0.125);
  EXPECT_EQ(pose["joints"]["X"]["stale"], false);
  EXPECT_EQ(pose["joints"]["C"]["unit"], "deg");
  EXPECT_EQ(pose["valid"], true);
}

TEST(ReplayCommand, SummaryCountsAddUpAroundBadLines) {
  std::string text = "# a comment candump never writes\n";
  text += "  vcan0  123   [1]  01\n";  // terminal format without time: a frame (unmapped), no time
  text += "(1765000000.000000) can0 181#801A060027000000\n";
  text += "(1765000000.000100) can0 182#50C3\n";  // too short for Y_ActualPosition
  text += "(1765000000.000100) can0 182#50C3000027000000\n";
  text += "(1765000000.000110) can0 123#ABC\n";                    // malformed
  text += "(1765000000.000120) can0 20000080#0000000000000000\n";  // error frame
  text += "(1765000000.000125) can0 183#A0BB0D0027000000\n";
  text += "(1765000000.000130) can0 183#R\n";  // remote
  ReplayOptions o;
  o.file = temp_file("summary.log", text);
  o.format = "summary";
  const ReplayRun r = replay(o);
  ASSERT_EQ(r.exit, Exit::success);
  EXPECT_EQ(r.err, o.file + ":6: odd number of hex digits in data\n");
  const auto s = nlohmann::json::parse(r.out);
  EXPECT_EQ(s["lines"], 9);
  EXPECT_EQ(s["skipped_lines"], 1);
  EXPECT_EQ(s["malformed_lines"], 1);
  EXPECT_EQ(s["frames"], 7);
  EXPECT_EQ(s["decoded_frames"], 3);
  EXPECT_EQ(s["unmapped_frames"], 3);
  EXPECT_EQ(s["decode_errors"], 1);
  EXPECT_EQ(s["decode_errors_by_message"]["Y_AXIS"], 1);
  EXPECT_EQ(s["poses"], 1);
  EXPECT_EQ(s["lines"].get<int>(), s["frames"].get<int>() + s["skipped_lines"].get<int>() +
                                       s["malformed_lines"].get<int>());
  EXPECT_EQ(s["frames"].get<int>(), s["decoded_frames"].get<int>() +
                                        s["unmapped_frames"].get<int>() +
                                        s["decode_errors"].get<int>());
  EXPECT_EQ(s["first_time"], "2025-12-06T05:46:40.000000Z");
  EXPECT_EQ(s["last_time"], "2025-12-06T05:46:40.000130Z");
  EXPECT_EQ(s["last_pose"]["position"].dump(), "[5.0,-40.0,0.0]");
}

TEST(ReplayCommand, FirstTwentyMalformedLinesThenACount) {
  std::string text;
  for (int i = 0; i < 25; ++i) text += "(1.000000) can0 12#00\n";
  text += "\n(1.000000) can0 181#00\n";
  ReplayOptions o;
  o.file = temp_file("bad.log", text);
  o.format = "summary";
  const ReplayRun r = replay(o);
  EXPECT_EQ(r.exit, Exit::success);
  std::istringstream lines(r.err);
  std::vector<std::string> err;
  for (std::string l; std::getline(lines, l);) err.push_back(l);
  ASSERT_EQ(err.size(), 23u);
  EXPECT_EQ(err[0], o.file + ":1: CAN id must have 3 or 8 hex digits");
  // The one X frame is too short to decode: the run says which axes it waited for.
  EXPECT_EQ(err[22], o.file +
                         ": no pose: never heard C (id 0x183, signal "
                         "C_AXIS.C_ActualPosition), X (id 0x181, signal "
                         "X_AXIS.X_ActualPosition), Y (id 0x182, signal "
                         "Y_AXIS.Y_ActualPosition)");
  EXPECT_EQ(err[19], o.file + ":20: CAN id must have 3 or 8 hex digits");
  EXPECT_EQ(err[20], o.file + ": 5 more malformed lines");
  EXPECT_EQ(err[21], o.file +
                         ": 1 of 27 lines read as frames, 1 skipped (blank, # comments, candump "
                         "notices), 25 malformed");
  EXPECT_EQ(nlohmann::json::parse(r.out)["last_pose"], nullptr);
}

TEST(ReplayCommand, AnInputWithoutFramesIsABadInputFile) {
  ReplayOptions o;
  o.file = temp_file("noframes.log", "# nothing\n\nhello\n");
  o.format = "summary";
  const ReplayRun r = replay(o);
  EXPECT_EQ(r.exit, Exit::failure);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err, o.file + ":3: missing CAN id\n" + o.file + ": no candump frame in 3 lines\n");
  o.file = temp_file("empty.log", "");
  EXPECT_EQ(replay(o).exit, Exit::success);  // an empty input is no input, not a bad one
}

TEST(ReplayCommand, FramesWithoutTimeGivePosesWithoutTime) {
  ReplayOptions o;
  o.file = temp_file("untimed.log",
                     "  can0  181   [8]  80 1A 06 00 27 00 00 00\n"
                     "  can0  182   [8]  50 C3 00 00 27 00 00 00\n"
                     "  can0  183   [8]  A0 BB 0D 00 27 00 00 00\n"
                     "  can0  181   [8]  80 1A 06 00 27 00 00 00\n");
  o.format = "jsonl";
  const ReplayRun r = replay(o);
  ASSERT_EQ(r.exit, Exit::success) << r.err;
  const auto pose = nlohmann::json::parse(r.out.substr(0, r.out.find('\n')));
  EXPECT_EQ(pose["time"], nullptr);
  EXPECT_EQ(pose["timestamp_ns"], nullptr);
  EXPECT_EQ(pose["skew_ns"], nullptr);
  EXPECT_EQ(pose["joints"]["X"]["time"], nullptr);
  EXPECT_EQ(pose["joints"]["X"]["age_ms"], nullptr);
  EXPECT_EQ(pose["valid"], true);
  EXPECT_EQ(pose["position"].dump(), "[5.0,-40.0,0.0]");
}

TEST(ReplayCommand, StrictStopsAtTheFirstMalformedLine) {
  ReplayOptions o;
  o.file = temp_file("strict.log",
                     "(1.000000) can0 181#00\n(1.000001) can0 181#0\n(1.000002) can0 18#0\n");
  o.strict = true;
  const ReplayRun r = replay(o);
  EXPECT_EQ(r.exit, Exit::failure);
  EXPECT_EQ(r.err, o.file + ":2: odd number of hex digits in data\n");
}

TEST(ReplayCommand, CsvHasTheContractHeader) {
  ReplayOptions o;
  o.file = kData + "xyc-example.log";
  o.format = "csv";
  const ReplayRun r = replay(o);
  EXPECT_EQ(r.out,
            "sequence,time,timestamp_ns,C,X,Y,x,y,z,qw,qx,qy,qz\n"
            "1,2025-12-06T05:46:40.000125Z,1765000000000125000,90.0,40.0,5.0,5.0,-40.0,0.0,0.5,-0."
            "5,-0.5,-0.5\n");
}

TEST(ReplayCommand, FrameModeGivesAPosePerAxisFrame) {
  ReplayOptions o;
  o.file = kData + "xyc-example.log";
  o.pose_on = "frame";
  std::string text;
  for (const char* l : {"(1765000000.000000) can0 181#801A060027000000\n",
                        "(1765000000.000100) can0 182#50C3000027000000\n",
                        "(1765000000.000125) can0 183#A0BB0D0027000000\n",
                        "(1765000000.001000) can0 181#801A060027000000\n",
                        "(1765000000.001100) can0 182#50C3000027000000\n"}) {
    text += l;
  }
  o.file = temp_file("frames.log", text);
  const ReplayRun r = replay(o);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 3);  // from the third frame on
}

TEST(ReplayCommand, GzipInput) {
  const std::string path = ::testing::TempDir() + "example.log.gz";
  std::ifstream in(kData + "xyc-example.log");
  std::stringstream text;
  text << in.rdbuf();
  gzFile gz = gzopen(path.c_str(), "wb");
  gzwrite(gz, text.str().data(), static_cast<unsigned>(text.str().size()));
  gzclose(gz);
  ReplayOptions o;
  o.file = path;
  o.format = "summary";
  EXPECT_EQ(nlohmann::json::parse(replay(o).out)["poses"], 1);
}

}  // namespace
}  // namespace toolpose::tools

namespace toolpose::tools {
namespace {

const std::string kExamples = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/";

// docs/interface.md, "Tools": CSV gains a `tool` column after the joints, the pose's active tool.
TEST(ReplayCommand, CsvHasAToolColumnOnAMachineWithTools) {
  ReplayOptions o;
  o.file = kExamples + "recordings/mill-turn-5axis-tool-change.log";
  o.machine_path = kExamples + "machines/mill-turn-5axis.json";
  o.format = "csv";
  const ReplayRun r = replay(o);
  ASSERT_EQ(r.exit, Exit::success) << r.err;
  std::istringstream lines(r.out);
  std::string header, row;
  std::getline(lines, header);
  EXPECT_EQ(header, "sequence,time,timestamp_ns,C,X,Y,Z,B,tool,x,y,z,qw,qx,qy,qz");
  std::vector<std::string> tools;
  while (std::getline(lines, row)) {
    std::vector<std::string> f;
    std::istringstream fields(row);
    for (std::string x; std::getline(fields, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), 16u) << row;
    if (tools.empty() || tools.back() != f[8]) tools.push_back(f[8]);
  }
  EXPECT_EQ(tools, (std::vector<std::string>{"1", "2", "7"}));
}

TEST(ReplayCommand, ToolNumberIsRefusedWhereTheRecordingCarriesTheTool) {
  ReplayOptions o;
  o.file = kExamples + "recordings/mill-turn-5axis-tool-change.log";
  o.machine_path = kExamples + "machines/mill-turn-5axis.json";
  o.tool_number = 3;
  try {
    replay(o);
    FAIL() << "no error";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(),
                 "--tool-number: machine 'mill-turn-5axis' takes its active tool from the "
                 "recording (tools.active)");
  }
  o.machine_path.clear();
  o.file = kData + "xyc-example.log";
  try {
    replay(o);
    FAIL() << "no error";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(),
                 "--tool-number: machine 'mill-turn-xyc' has no tools (give \"tools\" in its "
                 "machine file)");
  }
}

// --- Channels (docs/interface.md, "Channels and buses") ---

const std::string kTwin = kData + "machines/twin/twin.json";

// A candump -l line of one int32 axis value (0.001 units) or a one-byte PLC value.
std::string line(double t, unsigned id, std::int64_t raw, int bytes = 4) {
  char buf[96];
  const auto u = static_cast<std::uint32_t>(raw);
  std::string data;
  for (int i = 0; i < bytes; ++i) {
    char b[3];
    std::snprintf(b, sizeof b, "%02X", (u >> (8 * i)) & 0xFF);
    data += b;
  }
  std::snprintf(buf, sizeof buf, "(%.6f) can0 %03X#%s\n", t, id, data.c_str());
  return buf;
}

// Ten cycles a millisecond apart, every axis of both channels in each; the PLC moves the lower
// channel's part to the sub-spindle before the sixth.
std::string twin_log() {
  std::string log;
  for (int k = 0; k < 10; ++k) {
    const double t = 1765000000.0 + 0.001 * k;
    if (k == 5) log += line(t - 0.0005, 0x300, 2, 1);
    for (unsigned id = 0x101; id <= 0x107; ++id)
      log += line(t + 0.00001 * (id - 0x100), id, 1000 * k + id);
  }
  return log;
}

// The twin's recording replayed with --channel `channel`.
ReplayOptions twin_options(const std::string& channel) {
  ReplayOptions o;
  o.file = temp_file("twin.log", twin_log());
  o.machine_path = kTwin;
  o.channel = channel;
  return o;
}

std::vector<nlohmann::ordered_json> lines_of(const std::string& out) {
  std::vector<nlohmann::ordered_json> v;
  std::istringstream in(out);
  for (std::string l; std::getline(in, l);) v.push_back(nlohmann::ordered_json::parse(l));
  return v;
}

// The jsonl poses of the twin's recording with --channel `channel`.
std::vector<nlohmann::ordered_json> twin_poses(const std::string& channel) {
  const ReplayRun r = replay(twin_options(channel));
  EXPECT_EQ(r.exit, Exit::success) << r.err;
  return lines_of(r.out);
}

TEST(ReplayChannels, TheFirstChannelByDefaultWithOnlyItsJoints) {
  const auto poses = twin_poses("");
  ASSERT_EQ(poses.size(), 10u);
  for (const auto& p : poses) {
    EXPECT_EQ(p["channel"], "upper");
    EXPECT_EQ(p["reference_frame"], "main_spindle");
    EXPECT_EQ(p["tool_frame"], "tip_upper");
    std::vector<std::string> joints;
    for (const auto& [name, j] : p["joints"].items()) joints.push_back(name);
    EXPECT_EQ(joints, (std::vector<std::string>{"C1", "X1", "B1"}));
  }
  EXPECT_EQ(poses[9]["sequence"], 10);
}

TEST(ReplayChannels, TheLowerChannelsReferenceSwitchesAtThePlcFrame) {
  const auto poses = twin_poses("lower");
  ASSERT_EQ(poses.size(), 10u);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    EXPECT_EQ(poses[k]["channel"], "lower");
    EXPECT_EQ(poses[k]["reference_frame"], k < 5 ? "main_spindle" : "sub_spindle") << k;
    EXPECT_EQ(poses[k]["joints"].size(), 5u);  // C1 W C2 Z2 X2
    EXPECT_EQ(poses[k]["valid"], true);
  }
}

TEST(ReplayChannels, AllGivesEveryChannelsPosesInTimeOrder) {
  const auto poses = twin_poses("all");
  ASSERT_EQ(poses.size(), 20u);
  std::map<std::string, int> per;
  std::int64_t last = 0;
  for (const auto& p : poses) {
    ++per[p["channel"].get<std::string>()];
    EXPECT_GE(p["timestamp_ns"].get<std::int64_t>(), last);
    last = p["timestamp_ns"].get<std::int64_t>();
  }
  EXPECT_EQ(per["upper"], 10);
  EXPECT_EQ(per["lower"], 10);
  // Each channel numbers its own poses.
  EXPECT_EQ(poses.back()["sequence"], 10);

  ReplayOptions o = twin_options("all");
  o.format = "summary";
  const auto summary = nlohmann::ordered_json::parse(replay(o).out);
  EXPECT_EQ(summary["poses"], 20);
  EXPECT_EQ(summary["poses_by_channel"].dump(), R"({"upper":10,"lower":10})");
  EXPECT_EQ(summary["decoded_frames"], 71);  // 70 axis frames and the PLC's
  EXPECT_EQ(summary["unmapped_frames"], 0);
  EXPECT_EQ(summary["reference_changes"], 1);
  EXPECT_EQ(summary["reference_errors"], 0);
}

TEST(ReplayChannels, UnknownChannelsAndOneChannelFormatsAreUsageErrors) {
  ReplayOptions o = twin_options("middle");
  EXPECT_THROW(
      {
        try {
          replay(o);
        } catch (const UsageError& e) {
          EXPECT_STREQ(e.what(), "--channel: unknown channel 'middle' (channels: upper, lower)");
          throw;
        }
      },
      UsageError);
  o.channel = "all";
  o.format = "csv";
  EXPECT_THROW(replay(o), UsageError);
  // A machine without channels has the one channel `main`.
  ReplayOptions plain;
  plain.file = kData + "xyc-example.log";
  plain.channel = "main";
  const ReplayRun r = replay(plain);
  ASSERT_EQ(r.exit, Exit::success);
  EXPECT_EQ(nlohmann::json::parse(r.out)["channel"], "main");
}

}  // namespace
}  // namespace toolpose::tools
