// Captures of the real candump (can-utils 2020.11, in the user-mode Linux guest; regenerate with
// tests/vcan/capture-styles.sh): every output style recorded the same frames at once, so each must
// read to the frames of the log-format capture — ids, flags, data, and the times the style shows.
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "toolpose/can/candump_file.hpp"

namespace toolpose::can {
namespace {

std::string slurp(const std::string& name) {
  std::ifstream in(std::string(TOOLPOSE_CANDUMP_STYLES) + "/" + name);
  EXPECT_TRUE(in) << name;
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Read {
  std::vector<CanFrame> frames;
  LineCounts counts;
  CandumpFile::RelativeTimes relative;
};

Read read(const std::string& name) {
  const std::string text = slurp(name);
  CandumpFile file(name, text);
  Read r;
  CanFrame f;
  for (;;) {
    const auto e = file.next(f);
    if (e == CandumpFile::Event::end) break;
    EXPECT_EQ(e, CandumpFile::Event::frame)
        << name << ":" << file.line_number() << ": " << file.error();
    if (e == CandumpFile::Event::frame) r.frames.push_back(f);
  }
  r.counts = file.counts();
  r.relative = file.relative_times();
  return r;
}

enum class Times { same, from_first, none };

void expect_same_frames(const std::string& name, Times times, bool shows_brs) {
  SCOPED_TRACE(name);
  const Read log = read("log.txt");
  const Read got = read(name);
  ASSERT_EQ(log.frames.size(), 38u);
  ASSERT_EQ(got.frames.size(), log.frames.size());
  EXPECT_EQ(got.counts.malformed, 0u);
  EXPECT_EQ(got.counts.lines, got.counts.frames + got.counts.skipped);
  const std::int64_t t0 = log.frames.front().timestamp_ns;
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    const CanFrame& a = log.frames[i];
    const CanFrame& b = got.frames[i];
    SCOPED_TRACE("frame " + std::to_string(i));
    EXPECT_EQ(b.id, a.id);
    EXPECT_EQ(b.extended, a.extended);
    EXPECT_EQ(b.remote, a.remote);
    EXPECT_EQ(b.error, a.error);
    EXPECT_EQ(b.fd, a.fd);
    if (shows_brs) {
      EXPECT_EQ(b.brs, a.brs);
    }
    EXPECT_EQ(b.interface_name(), a.interface_name());
    ASSERT_EQ(b.length, a.length);
    EXPECT_TRUE(std::equal(a.payload().begin(), a.payload().end(), b.payload().begin()));
    switch (times) {
      case Times::same:
        EXPECT_EQ(b.timestamp_ns, a.timestamp_ns);
        break;
      case Times::from_first:
        EXPECT_EQ(b.timestamp_ns, a.timestamp_ns - t0);
        break;
      case Times::none:
        EXPECT_EQ(b.timestamp_ns, kNoTimestamp);
        break;
    }
  }
}

TEST(CandumpStyles, TheCaptureHoldsFramesOfEveryKind) {
  const Read log = read("log.txt");
  bool ext = false, remote = false, fd = false, brs = false, error = false, empty = false;
  for (const CanFrame& f : log.frames) {
    ext |= f.extended, remote |= f.remote, fd |= f.fd, brs |= f.brs, error |= f.error;
    empty |= !f.remote && f.length == 0;
  }
  EXPECT_TRUE(ext && remote && fd && brs && error && empty);
  EXPECT_EQ(log.counts.skipped, 0u);
}

TEST(CandumpStyles, DefaultTerminalFormatHasNoTimes) {
  expect_same_frames("default.txt", Times::none, false);
}
TEST(CandumpStyles, AbsoluteTimes) {
  expect_same_frames("ta.txt", Times::same, false);
}
TEST(CandumpStyles, DateTimes) {
  expect_same_frames("tA.txt", Times::same, false);
}
TEST(CandumpStyles, ExtraColumns) {
  expect_same_frames("x.txt", Times::none, true);
}
TEST(CandumpStyles, AsciiColumns) {
  expect_same_frames("a.txt", Times::none, false);
}
TEST(CandumpStyles, AllAtOnce) {
  expect_same_frames("ta-x-e-a.txt", Times::same, true);
}

TEST(CandumpStyles, ZeroBasedTimesAreOffsets) {
  expect_same_frames("tz.txt", Times::from_first, false);
  EXPECT_EQ(read("tz.txt").relative, CandumpFile::RelativeTimes::offsets);
}

TEST(CandumpStyles, DeltaTimesAreSummed) {
  expect_same_frames("td.txt", Times::from_first, false);
  EXPECT_EQ(read("td.txt").relative, CandumpFile::RelativeTimes::deltas);
}

TEST(CandumpStyles, ErrorDetailsAreSkippedLines) {
  expect_same_frames("e.txt", Times::none, false);
  const Read e = read("e.txt");
  EXPECT_EQ(e.counts.skipped, 1u);  // "\tcontroller-problem{rx-error-warning}"
  EXPECT_EQ(e.counts.lines, 39u);
}

TEST(CandumpFile, NoticesCommentsAndBlankLinesAreSkipped) {
  CandumpFile file(
      "t",
      "# a comment\n\n   \t\nDROPCOUNT: dropped 3 CAN frames on 'can0' socket (total drops 3)\n"
      "  can0  181   [1]  01\n");
  CanFrame f;
  ASSERT_EQ(file.next(f), CandumpFile::Event::frame);
  EXPECT_EQ(f.timestamp_ns, kNoTimestamp);
  EXPECT_EQ(file.next(f), CandumpFile::Event::end);
  EXPECT_EQ(file.counts().skipped, 4u);
  EXPECT_EQ(file.no_frame_error(), "");
}

TEST(CandumpFile, TabLinesAreErrorDetailsOnlyAfterAnErrorFrame) {
  CandumpFile file("t", "  can0  181   [1]  01\n\tcontroller-problem\n");
  CanFrame f;
  ASSERT_EQ(file.next(f), CandumpFile::Event::frame);
  EXPECT_EQ(file.next(f), CandumpFile::Event::malformed);
}

TEST(CandumpFile, AnInputWithoutFramesSaysSo) {
  CandumpFile file("capture.txt", "# only\n\nnot a frame\n");
  CanFrame f;
  while (file.next(f) != CandumpFile::Event::end) {
  }
  EXPECT_EQ(file.no_frame_error(), "capture.txt: no candump frame in 3 lines");
  CandumpFile empty("empty.log", "");
  EXPECT_EQ(empty.next(f), CandumpFile::Event::end);
  EXPECT_EQ(empty.no_frame_error(), "");
}

TEST(CandumpFile, IncreasingDeltasBeforeTheFirstDecreaseAreSummedToo) {
  // 0, 1, 2, 3, then 1: deltas; read ahead, the first lines are summed as well.
  CandumpFile file("t",
                   " (000.000000)  can0  181   [0] \n (000.001000)  can0  181   [0] \n"
                   " (000.002000)  can0  181   [0] \n (000.001000)  can0  181   [0] \n");
  CanFrame f;
  std::vector<std::int64_t> t;
  while (file.next(f) == CandumpFile::Event::frame) t.push_back(f.timestamp_ns);
  EXPECT_EQ(t, (std::vector<std::int64_t>{0, 1'000'000, 3'000'000, 4'000'000}));
}

}  // namespace
}  // namespace toolpose::can
