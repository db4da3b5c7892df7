#include "toolpose/can/line_reader.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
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

// A pipe (standard input, a FIFO) is read as its data comes: a line is there as soon as it is
// written, never after a block has filled; gzip on a pipe is inflated; a cancel ends the wait.
class Fifo {
 public:
  Fifo() : path_(temp_path(".fifo")) {
    ::unlink(path_.c_str());
    EXPECT_EQ(::mkfifo(path_.c_str(), 0600), 0);
  }
  ~Fifo() { ::unlink(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(LineReader, APipeGivesEachLineAsItComes) {
  Fifo fifo;
  std::FILE* writer = nullptr;
  std::thread open_writer([&] { writer = std::fopen(fifo.path().c_str(), "w"); });
  LineReader r(fifo.path());  // opens when the writer does
  open_writer.join();
  ASSERT_NE(writer, nullptr);
  std::string_view line;
  for (const char* text : {"first", "second"}) {
    std::fprintf(writer, "%s\n", text);
    std::fflush(writer);  // one line, and the pipe stays open: gzread would wait for 256 KiB
    ASSERT_TRUE(r.next(line));
    EXPECT_EQ(line, text);
  }
  std::fclose(writer);
  EXPECT_FALSE(r.next(line));
  EXPECT_EQ(r.size(), 0u);  // unknown for a pipe
}

TEST(LineReader, GzipOnAPipeIsInflated) {
  Fifo fifo;
  // Two gzip members, as `cat a.gz b.gz` makes.
  std::string gz;
  for (const char* text : {"one\ntwo\n", "three\n"}) {
    z_stream z{};
    ASSERT_EQ(deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
    std::string out(256, '\0');
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(text));
    z.avail_in = static_cast<uInt>(std::strlen(text));
    z.next_out = reinterpret_cast<Bytef*>(out.data());
    z.avail_out = static_cast<uInt>(out.size());
    ASSERT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
    out.resize(out.size() - z.avail_out);
    deflateEnd(&z);
    gz += out;
  }
  std::thread writer([&] {
    std::FILE* f = std::fopen(fifo.path().c_str(), "w");
    std::fwrite(gz.data(), 1, gz.size(), f);
    std::fclose(f);
  });
  LineReader r(fifo.path());
  std::vector<std::string> lines;
  std::string_view line;
  while (r.next(line)) lines.emplace_back(line);
  writer.join();
  EXPECT_EQ(lines, (std::vector<std::string>{"one", "two", "three"}));
}

TEST(LineReader, ACancelEndsTheWaitOnAPipe) {
  Fifo fifo;
  std::FILE* writer = nullptr;
  std::thread open_writer([&] { writer = std::fopen(fifo.path().c_str(), "w"); });
  ReadCancel cancel;
  LineReader r(fifo.path(), 1 << 20, &cancel);
  open_writer.join();
  std::thread canceller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    cancel.cancel();
  });
  std::string_view line;
  EXPECT_FALSE(r.next(line));  // the writer never writes: the cancel ends it, as an end
  canceller.join();
  std::fclose(writer);
}

TEST(LineReader, AQuietPipeCallsIdleAboutOnceASecond) {
  Fifo fifo;
  std::FILE* writer = nullptr;
  std::thread open_writer([&] { writer = std::fopen(fifo.path().c_str(), "w"); });
  ReadCancel cancel;
  std::atomic<int> idles{0};
  cancel.idle = [&] {
    if (++idles == 2) cancel.cancel();
  };
  LineReader r(fifo.path(), 1 << 20, &cancel);
  open_writer.join();
  std::string_view line;
  EXPECT_FALSE(r.next(line));  // two idle seconds, then the cancel
  EXPECT_EQ(idles.load(), 2);
  std::fclose(writer);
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
