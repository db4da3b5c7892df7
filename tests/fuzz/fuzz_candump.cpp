// libFuzzer: the candump line parser. Any line either parses or says why; the fast path for plain
// log lines agrees with the full grammar (reached with a leading blank); a parsed frame written in
// log format parses back to the same frame.
#include <array>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "toolpose/can/candump.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace toolpose::can;
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  CanFrame f;
  const LineResult r = parse_candump_line(line, f);
  if (r.kind == LineKind::malformed && r.error.empty()) std::abort();
  CanFrame full;
  const LineResult rf = parse_candump_line(" " + std::string(line), full);
  if (rf.kind != r.kind || rf.error != r.error || rf.has_timestamp != r.has_timestamp) std::abort();
  if (r.kind == LineKind::frame &&
      (full.id != f.id || full.length != f.length || full.extended != f.extended ||
       full.remote != f.remote || full.error != f.error || full.fd != f.fd ||
       full.raw_dlc != f.raw_dlc || full.timestamp_ns != f.timestamp_ns ||
       full.interface != f.interface || full.data != f.data)) {
    std::abort();
  }
  if (r.kind != LineKind::frame || !r.has_timestamp || f.timestamp_ns < 0) return 0;
  std::array<char, kMaxLogLineLength> out;
  const std::size_t n = format_log_line(f, out);
  if (n > out.size()) std::abort();
  CanFrame back;
  if (parse_candump_line(std::string_view(out.data(), n - 1), back).kind != LineKind::frame)
    std::abort();
  // Log lines keep microseconds; everything else must survive.
  if (back.id != f.id || back.length != f.length || back.extended != f.extended ||
      back.remote != f.remote || back.error != f.error || back.fd != f.fd || back.brs != f.brs ||
      back.esi != f.esi || back.raw_dlc != f.raw_dlc ||
      back.interface_name() != f.interface_name() ||
      back.timestamp_ns / 1000 != f.timestamp_ns / 1000) {
    std::abort();
  }
  for (std::size_t i = 0; i < f.payload().size(); ++i) {
    if (back.data[i] != f.data[i]) std::abort();
  }
  return 0;
}
