#include "toolpose/can/candump.hpp"

#include <array>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace toolpose::can {
namespace {

CanFrame parse_ok(std::string_view line, bool expect_time = true) {
  CanFrame f;
  const LineResult r = parse_candump_line(line, f);
  EXPECT_EQ(r.kind, LineKind::frame) << line << ": " << r.error;
  EXPECT_EQ(r.has_timestamp, expect_time) << line;
  return f;
}

std::vector<int> bytes(const CanFrame& f) {
  return std::vector<int>(f.payload().begin(), f.payload().end());
}

// The vectorised parts of the log-line fast path (the interface name and the eight data bytes,
// 16 bytes at once) against the full grammar, which a leading blank selects: every byte value
// in every position of both, names of every length, and lines that end right after them.
TEST(Candump, FastPathVectorsAgreeWithTheFullGrammarForEveryByte) {
  auto same = [](const std::string& line) {
    CanFrame fast, full;
    const LineResult a = parse_candump_line(line, fast);
    const LineResult b = parse_candump_line(" " + line, full);
    if (a.kind != b.kind || a.error != b.error) return false;
    return a.kind != LineKind::frame ||
           (fast.id == full.id && fast.length == full.length && fast.data == full.data &&
            fast.interface == full.interface && fast.timestamp_ns == full.timestamp_ns);
  };
  const std::string head = "(1765000000.000120) ";
  const std::string data = "0123456789aBcDeF";
  std::size_t frames = 0;
  for (int b = 0; b < 256; ++b) {
    const char c = static_cast<char>(b);
    if (c == '\n' || c == '\r') continue;  // line ends: not inside a line
    for (std::size_t k = 0; k < data.size(); ++k) {
      std::string d = data;
      d[k] = c;
      for (const std::string& tail : {std::string(), std::string(" T")}) {
        const std::string line = head + "can0 181#" + d + tail;
        ASSERT_TRUE(same(line)) << "data byte " << b << " at " << k;
        CanFrame f;
        frames += parse_candump_line(line, f).kind == LineKind::frame;
      }
    }
    for (std::size_t k = 0; k < 15; ++k) {
      std::string name = "vcan_longer_nam";  // 15 characters: the longest a name may be
      name[k] = c;
      ASSERT_TRUE(same(head + name + " 181#" + data)) << "name byte " << b << " at " << k;
      ASSERT_TRUE(same(head + name.substr(0, k + 1) + " 181#" + data));
    }
  }
  EXPECT_GE(frames, 2u * 16 * 22);  // each of the 22 hex digits in each place stays a frame
  // 16 characters is one too many; a name may end the line's vector exactly.
  CanFrame f;
  EXPECT_EQ(parse_candump_line(head + "abcdefghijklmnop 181#" + data, f).kind, LineKind::malformed);
  EXPECT_EQ(parse_candump_line(head + "abcdefghijklmno 181#" + data, f).kind, LineKind::frame);
  EXPECT_EQ(f.interface_name(), "abcdefghijklmno");
  EXPECT_EQ(f.data[7], 0xEF);
  EXPECT_EQ(parse_candump_line(head + "c 123#00", f).kind, LineKind::frame);  // shorter than 16
  EXPECT_EQ(f.interface_name(), "c");
}

TEST(Candump, LogLineStandard) {
  const CanFrame f = parse_ok("(1436509052.249713) vcan0 123#DEADBEEF");
  EXPECT_EQ(f.timestamp_ns, 1436509052249713000);
  EXPECT_EQ(f.interface_name(), "vcan0");
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_FALSE(f.extended);
  EXPECT_FALSE(f.fd);
  EXPECT_EQ(f.length, 4);
  EXPECT_EQ(bytes(f), (std::vector<int>{0xDE, 0xAD, 0xBE, 0xEF}));
}

// Found by fuzz_candump: `candump -x` prints `- -` for classic frames; B or E there would be lost
// when the frame is written again, so the line is refused, naming why.
TEST(Candump, FdFlagsOnAClassicFrameAreRefused) {
  CanFrame f;
  const LineResult r =
      parse_candump_line("(742.734355)  vcan0  TX - E  183   [8]  01 00 00 00 27 00 00 00", f);
  EXPECT_EQ(r.kind, LineKind::malformed);
  EXPECT_EQ(r.error, "the flags 'B' and 'E' belong to CAN FD frames ([NN])");
  const LineResult ok =
      parse_candump_line("(742.734355)  vcan0  TX - -  183   [8]  01 00 00 00 27 00 00 00", f);
  EXPECT_EQ(ok.kind, LineKind::frame);
}

TEST(Candump, LogLineVariants) {
  CanFrame f = parse_ok("(1436509052.249713123) can0 12345678#11.22.33 R");
  EXPECT_EQ(f.timestamp_ns, 1436509052249713123);
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 0x12345678u);
  EXPECT_EQ(bytes(f), (std::vector<int>{0x11, 0x22, 0x33}));
  f = parse_ok("(0000000001.000001) vcan0 7FF# T");
  EXPECT_EQ(f.id, 0x7FFu);
  EXPECT_EQ(f.length, 0);
  EXPECT_EQ(f.timestamp_ns, 1000001000);
  f = parse_ok("(1.000000) vcan0 00000123#aa\r");  // 8 digits make it extended, even if small
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(bytes(f), std::vector<int>{0xAA});
}

TEST(Candump, RemoteFrames) {
  CanFrame f = parse_ok("(1.000000) vcan0 123#R");
  EXPECT_TRUE(f.remote);
  EXPECT_EQ(f.length, 0);
  EXPECT_TRUE(f.payload().empty());
  f = parse_ok("(1.000000) vcan0 123#R5");
  EXPECT_EQ(f.length, 5);
  EXPECT_TRUE(f.payload().empty());
  f = parse_ok("(1.000000) vcan0 123#r8_9");
  EXPECT_EQ(f.length, 8);
  EXPECT_EQ(f.raw_dlc, 9);
}

TEST(Candump, RawDlcOnEightBytes) {
  const CanFrame f = parse_ok("(1.000000) vcan0 123#1122334455667788_E");
  EXPECT_EQ(f.length, 8);
  EXPECT_EQ(f.raw_dlc, 14);
}

TEST(Candump, FdFramesWithAnyFlagNibble) {
  CanFrame f = parse_ok("(1.000000) vcan0 123##1112233");
  EXPECT_TRUE(f.fd);
  EXPECT_TRUE(f.brs);
  EXPECT_FALSE(f.esi);
  EXPECT_EQ(bytes(f), (std::vector<int>{0x11, 0x22, 0x33}));
  f = parse_ok("(1.000000) vcan0 123##6.00.01.02.03.04.05.06.07.08.09.0A.0B");  // FDF|ESI, sep
  EXPECT_TRUE(f.esi);
  EXPECT_FALSE(f.brs);
  EXPECT_EQ(f.length, 12);
  EXPECT_EQ(f.data[11], 0x0B);
  f = parse_ok("(1.000000) vcan0 1FFFFFFF##0");
  EXPECT_TRUE(f.fd);
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.length, 0);
  std::string sixty_four = "(1.000000) vcan0 123##4";
  for (int i = 0; i < 64; ++i) sixty_four += "A5";
  f = parse_ok(sixty_four);
  EXPECT_EQ(f.length, 64);
}

TEST(Candump, ErrorFramesByTheFlagAlone) {
  const CanFrame f = parse_ok("(1.000000) vcan0 20000080#0000000000000000");
  EXPECT_TRUE(f.error);
  EXPECT_FALSE(f.extended);
  EXPECT_EQ(f.id, 0x80u);
  EXPECT_EQ(f.length, 8);
}

TEST(Candump, HumanDefaultFormat) {
  CanFrame f = parse_ok("  vcan0  123   [4]  DE AD BE EF", false);
  EXPECT_EQ(f.interface_name(), "vcan0");
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(bytes(f), (std::vector<int>{0xDE, 0xAD, 0xBE, 0xEF}));
  f = parse_ok("  vcan0  12345678   [8]  11 22 33 44 55 66 77 88", false);
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.length, 8);
  f = parse_ok("  vcan0  123   [2]  remote request", false);
  EXPECT_TRUE(f.remote);
  EXPECT_EQ(f.length, 2);
  f = parse_ok("  vcan0  123  [12]  00 01 02 03 04 05 06 07 08 09 0A 0B", false);
  EXPECT_TRUE(f.fd);
  EXPECT_EQ(f.length, 12);
  f = parse_ok("  vcan0  20000004   [8]  00 04 00 00 00 00 00 00   ERRORFRAME", false);
  EXPECT_TRUE(f.error);
  EXPECT_EQ(f.id, 4u);
  f = parse_ok("  vcan0  123   [3]  41 42 43               'ABC'", false);  // candump -a
  EXPECT_EQ(bytes(f), (std::vector<int>{0x41, 0x42, 0x43}));
  f = parse_ok("  vcan0  123   {9}  11 22 33 44 55 66 77 88", false);  // candump -8
  EXPECT_EQ(f.length, 8);
  EXPECT_EQ(f.raw_dlc, 9);
  f = parse_ok("  vcan0  RX B -  123  [08]  01 02 03 04 05 06 07 08", false);  // candump -x
  EXPECT_TRUE(f.fd);
  EXPECT_TRUE(f.brs);
  EXPECT_FALSE(f.esi);
}

TEST(Candump, HumanTimestampPrefixes) {
  CanFrame f = parse_ok(" (1436509052.249713)  vcan0  123   [1]  01");  // -ta
  EXPECT_EQ(f.timestamp_ns, 1436509052249713000);
  f = parse_ok(" (000.000125)  vcan0  123   [1]  01");  // -td / -tz
  EXPECT_EQ(f.timestamp_ns, 125000);
  f = parse_ok(" (2015-07-10 08:17:32.249713)  vcan0  123   [2]  remote request");  // -tA, UTC
  EXPECT_EQ(f.timestamp_ns, 1436516252249713000);
  EXPECT_TRUE(f.remote);
}

TEST(Candump, BlankAndCommentLinesAreSkipped) {
  CanFrame f;
  EXPECT_EQ(parse_candump_line("", f).kind, LineKind::skipped);
  EXPECT_EQ(parse_candump_line("   \t\r", f).kind, LineKind::skipped);
  EXPECT_EQ(parse_candump_line("# recorded on the lathe", f).kind, LineKind::skipped);
}

struct Bad {
  const char* line;
  const char* reason;
};

TEST(Candump, NulInTheInterfaceNameIsRefused) {  // found by fuzzing
  CanFrame f;
  const LineResult r = parse_candump_line(
      std::string_view(" (2015-07-10 08:17:32.249713)  \0\0vcan0  123   [2]  remote request", 66),
      f);
  EXPECT_EQ(r.kind, LineKind::malformed);
  EXPECT_EQ(r.error, "interface name has a character that is not allowed");
}

TEST(Candump, MalformedLinesSayWhy) {
  const Bad cases[] = {
      {"(1.000000) vcan0 123#ABC", "odd number of hex digits in data"},
      {"(1.000000) vcan0 123#AB.C", "odd number of hex digits in data"},
      {"(1.000000) vcan0 12#AB", "CAN id must have 3 or 8 hex digits"},
      {"(1.000000) vcan0 1234#AB", "CAN id must have 3 or 8 hex digits"},
      {"(1.000000) vcan0 12G#AB", "CAN id is not hexadecimal"},
      {"(1.000000) vcan0 800#AB", "standard CAN id above 7FF"},
      {"(1.000000) vcan0 40000000#AB", "extended CAN id above 1FFFFFFF"},
      {"(1.000000) vcan0 123AB", "missing '#' after CAN id"},
      {"(1.000000 vcan0 123#AB", "missing ')' after timestamp"},
      {"(1.0000) vcan0 123#AB", "timestamp needs 6 or 9 fractional digits"},
      {"(1x.000000) vcan0 123#AB", "timestamp is not a number"},
      {"(123456789012.000000) vcan0 123#AB", "timestamp out of range"},
      {"(1.000000)", "missing interface name"},
      {"(1.000000) vcan0", "missing frame after interface name"},
      {"(1.000000) averyveryverylongname 123#00", "interface name longer than 15 characters"},
      {"(1.000000) vcan0 123#112233445566778899", "more than 8 data bytes in a classic frame"},
      {"(1.000000) vcan0 123##01122334455667788AA",
       "CAN FD frame length must be 0-8, 12, 16, 20, 24, 32, 48 or 64 bytes"},
      {"(1.000000) vcan0 123##", "CAN FD frame needs a flags digit after ##"},
      {"(1.000000) vcan0 123#R9", "remote frame length must be 0 to 8"},
      {"(1.000000) vcan0 123#11223344_9", "raw DLC _X needs 8 data bytes and a DLC of 9 to F"},
      {"(1.000000) vcan0 123#1122334455667788_7",
       "raw DLC _X needs 8 data bytes and a DLC of 9 to F"},
      {"(1.000000) vcan0 123#ZZ", "data is not hexadecimal"},
      {"(1.000000) vcan0 123#AA extra", "unexpected text after frame"},
      {"(1.000000) vcan0 20000000#R", "error frames cannot be remote frames"},
      {"(1.000000) vcan0 45123#81:00:12345678#11", "CAN id must have 3 or 8 hex digits"},
      {"  vcan0  123   [4]  DE AD BE", "fewer data bytes than the length says"},
      {"  vcan0  123   [2]  DE AD BE", "more data bytes than the length says"},
      {"  vcan0  123   [2]  DE A", "odd number of hex digits in data"},
      {"  vcan0  123   4  DE AD", "expected a length like [4], [12] or {9} after the CAN id"},
      {"  vcan0  123   [9]  00", "more than 8 data bytes in a classic frame"},
      {"  vcan0  123  [13]  00",
       "CAN FD frame length must be 0-8, 12, 16, 20, 24, 32, 48 or 64 bytes"},
      {" (2015-13-10 08:17:32.249713)  vcan0  123   [0]", "date timestamp out of range"},
      {" (2015-07-10 08:17.249713)  vcan0  123   [0]",
       "date timestamp must be YYYY-MM-DD HH:MM:SS.FRACTION"},
      {"garbage", "missing CAN id"},
      {"(9999999999.000000) vcan0 123#00", "timestamp out of range"},  // found by fuzzing
      {"(1.000000) \x01vcan0 123#00", "interface name has a character that is not allowed"},
      {"(1.000000) vc/an0 123#00", "interface name has a character that is not allowed"},
      {" (9999-07-10 08:17:32.249713)  vcan0  123   [0]", "date timestamp out of range"},
      {" (1969-12-31 23:59:59.000000)  vcan0  123   [0]", "date timestamp out of range"},
  };
  for (const Bad& b : cases) {
    CanFrame f;
    const LineResult r = parse_candump_line(b.line, f);
    EXPECT_EQ(r.kind, LineKind::malformed) << b.line;
    EXPECT_EQ(r.error, b.reason) << b.line;
  }
}

std::string log_line(const CanFrame& f) {
  std::array<char, kMaxLogLineLength> buf;
  return std::string(buf.data(), format_log_line(f, buf));
}

TEST(Candump, WritesTheLogFormatExactly) {
  CanFrame f;
  f.set_interface("can0");
  f.timestamp_ns = 1765000000000125999;  // microseconds are truncated, as candump's tv_usec
  f.id = 0x181;
  f.length = 8;
  const std::uint8_t d[] = {0x40, 0x1A, 0x06, 0x00, 0x27, 0x00, 0x00, 0x00};
  std::copy(std::begin(d), std::end(d), f.data.begin());
  EXPECT_EQ(log_line(f), "(1765000000.000125) can0 181#401A060027000000\n");
  f.timestamp_ns = 5'000'001'000;
  EXPECT_EQ(log_line(f).substr(0, 20), "(0000000005.000001) ");
}

TEST(Candump, WriteThenParseRoundTrips) {
  const char* lines[] = {
      "(1436509052.249713) vcan0 123#DEADBEEF\n",
      "(1436509052.249713) vcan0 12345678#\n",
      "(1436509052.249713) vcan0 123#R\n",
      "(1436509052.249713) vcan0 123#R3\n",
      "(1436509052.249713) vcan0 123#R8_A\n",
      "(1436509052.249713) vcan0 123#1122334455667788_F\n",
      "(1436509052.249713) vcan0 123##3001122\n",
      "(1436509052.249713) vcan0 1ABCDEF0##1000102030405060708090A0B\n",
      "(1436509052.249713) vcan0 20000080#0000000000000000\n",
  };
  for (const char* line : lines) {
    CanFrame f;
    ASSERT_EQ(parse_candump_line(std::string_view(line).substr(0, std::strlen(line) - 1), f).kind,
              LineKind::frame)
        << line;
    EXPECT_EQ(log_line(f), line);
  }
}

// Lines exactly as candump -l writes them take a fast path; a leading blank sends the same line
// through the full grammar. Both must agree on every line, valid or not, to the last field.
void expect_same_as_full_grammar(const std::string& line) {
  CanFrame fast, full;
  const LineResult a = parse_candump_line(line, fast);
  const LineResult b = parse_candump_line(" " + line, full);
  ASSERT_EQ(a.kind, b.kind) << line << " | " << a.error << " | " << b.error;
  ASSERT_EQ(a.error, b.error) << line;
  ASSERT_EQ(a.has_timestamp, b.has_timestamp) << line;
  if (a.kind != LineKind::frame) return;
  ASSERT_EQ(std::memcmp(&fast.id, &full.id, sizeof fast.id), 0) << line;
  ASSERT_TRUE(fast.length == full.length && fast.raw_dlc == full.raw_dlc &&
              fast.extended == full.extended && fast.remote == full.remote &&
              fast.error == full.error && fast.fd == full.fd && fast.brs == full.brs &&
              fast.esi == full.esi && fast.timestamp_ns == full.timestamp_ns &&
              fast.interface == full.interface && fast.data == full.data)
      << line;
}

TEST(Candump, TheFastPathAgreesWithTheFullGrammar) {
  const std::vector<std::string> lines = {
      "(1436509052.249713) vcan0 123#DEADBEEF",
      "(1436509052.249713123) can0 7FF#0011223344556677",
      "(1436509052.249713) can0 800#00",
      "(1436509052.249713) can0 12345678#",
      "(1436509052.249713) can0 3FFFFFFF#00",
      "(1436509052.249713) can0 20000080#0000000000000000",
      "(1436509052.249713) can0 123#001122334455667788",
      "(1436509052.249713) can0 123#0",
      "(1436509052.249713) can0 123#ABC R",
      "(1436509052.249713) can0 123#AB R",
      "(1436509052.249713) can0 123#AB T",
      "(1436509052.249713) can0 123#AB X",
      "(1436509052.249713) can0 123#AB  R",
      "(1436509052.249713) can0 123#R",
      "(1436509052.249713) can0 123##1AB",
      "(1436509052.249713) can0 123#11.22",
      "(1436509052.249713) can0 123#1122334455667788_9",
      "(1436509052.249713)  can0 123#11",
      "(1436509052.249713) can0  123#11",
      "(1436509052.249713) c/n0 123#11",
      "(1436509052.249713) averyveryverylongname 123#11",
      "(1436509052.24971) can0 123#11",
      "(99999999999.249713) can0 123#11",
      "(9223372036.000000) can0 123#11",
      "(1436509052.249713 can0 123#11",
      "(1436509052) can0 123#11",
      "(.249713) can0 123#11",
      "(1436509052.249713) can0 12#11",
      "(1436509052.249713) can0 12G#11",
      "(1436509052.249713) can0 123",
      "(1436509052.249713) can0",
      "(1436509052.249713)",
      "(2025-12-06 05:46:40.000000) can0 123 [1] 11",
      "(1436509052.249713) can0 123 [2] 11 22",
      "(1436509052.249713) can0 123#0011223344556677 R",
      "(1436509052.249713) can0 123#0011223344556677 X",
      "(1436509052.249713) can0 123#00112233445566778",
      "(1436509052.249713) can0 123#001122334455667G",
      "(1436509052.249713) can0 1234#00",
      "(1436509052.249713) can0 FFF#00",
      "(1436509052.249713) can0 0000007B#0011223344556677",
      "(1436509052.249713) can0 #00",
  };
  for (const auto& line : lines) expect_same_as_full_grammar(line);
  // Every single-character change of a valid line.
  const std::string valid = "(1436509052.249713) vcan0 1AB#00112233445566EE";
  const char alphabet[] = "0123456789aAfFgG#. ()_/-RT\t";
  for (std::size_t i = 0; i < valid.size(); ++i) {
    for (const char c : std::string_view(alphabet)) {
      std::string changed = valid;
      changed[i] = c;
      expect_same_as_full_grammar(changed);
      expect_same_as_full_grammar(valid.substr(0, i) + c + valid.substr(i));
      expect_same_as_full_grammar(valid.substr(0, i) + valid.substr(i + 1));
    }
  }
}

}  // namespace
}  // namespace toolpose::can
