#include "toolpose/can/line_reader.hpp"

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <zlib.h>

namespace toolpose::can {
namespace {

std::string temp_path(const char* suffix) {
  return ::testing::TempDir() + "line_reader_" +
         ::testing::UnitTest::GetInstance()->current_test_info()->name() + suffix;
}

std::vector<std::string> read_all(const std::string& path, std::size_t block) {
  LineReader r(path, block);
  std::vector<std::string> lines;
  std::string_view line;
  while (r.next(line)) {
    lines.emplace_back(line);
    EXPECT_EQ(r.line_number(), lines.size());
  }
  return lines;
}

TEST(LineReader, SplitsLinesAcrossBlocks) {
  const std::string path = temp_path(".log");
  std::ofstream(path) << "first\nsecond line is longer than the block\n\nlast without newline";
  const std::vector<std::string> expected = {"first", "second line is longer than the block", "",
                                             "last without newline"};
  EXPECT_EQ(read_all(path, 8), expected);  // tiny blocks force refills and growth
  EXPECT_EQ(read_all(path, 1 << 20), expected);
}

TEST(LineReader, ReadsGzipTransparently) {
  const std::string path = temp_path(".log.gz");
  gzFile gz = gzopen(path.c_str(), "wb");
  ASSERT_NE(gz, nullptr);
  std::string text;
  for (int i = 0; i < 10000; ++i)
    text += "(1.000000) vcan0 123#" + std::to_string(i % 100 + 100) + "\n";
  gzwrite(gz, text.data(), static_cast<unsigned>(text.size()));
  gzclose(gz);
  const auto lines = read_all(path, 4096);
  ASSERT_EQ(lines.size(), 10000u);
  EXPECT_EQ(lines[9999], "(1.000000) vcan0 123#199");
}

TEST(LineReader, MissingFileIsNamed) {
  try {
    LineReader r("/nonexistent/file.log");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/file.log: cannot open: No such file or directory");
  }
  EXPECT_THROW(LineReader("/tmp"), InputError);
}

}  // namespace
}  // namespace toolpose::can

namespace toolpose::can {
namespace {

TEST(LineReader, ReadsFromMemory) {
  const std::string_view text = "one\ntwo\n\nthree";
  LineReader r("<memory>", text);
  std::vector<std::string> lines;
  std::string_view line;
  while (r.next(line)) lines.emplace_back(line);
  EXPECT_EQ(lines, (std::vector<std::string>{"one", "two", "", "three"}));
  EXPECT_EQ(r.line_number(), 4u);
  EXPECT_EQ(r.name(), "<memory>");
}

}  // namespace
}  // namespace toolpose::can
