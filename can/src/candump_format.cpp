// Frames as `candump -l` writes them (docs/interface.md, "candump lines"): the writer half of
// candump.hpp, for `toolpose sim`, `decode` and the tests' round trips.
#include <cstdint>
#include <cstring>

#include "toolpose/can/candump.hpp"

namespace toolpose::can {

namespace {

constexpr char kHex[] = "0123456789ABCDEF";

char* put_hex(char* p, std::uint32_t v, int digits) {
  for (int k = digits - 1; k >= 0; --k) p[k] = kHex[v & 0xF], v >>= 4;
  return p + digits;
}

char* put_decimal(char* p, std::uint64_t v, int width) {
  char tmp[20];
  int n = 0;
  do {
    tmp[n++] = static_cast<char>('0' + v % 10);
    v /= 10;
  } while (v != 0);
  for (int k = n; k < width; ++k) *p++ = '0';
  while (n > 0) *p++ = tmp[--n];
  return p;
}

}  // namespace

std::size_t format_log_line(const CanFrame& f, std::span<char> out) {
  char* p = out.data();
  std::int64_t sec = f.timestamp_ns / 1'000'000'000;
  std::int64_t rem = f.timestamp_ns % 1'000'000'000;
  if (rem < 0) {
    rem += 1'000'000'000;
    --sec;
  }
  *p++ = '(';
  p = put_decimal(p, static_cast<std::uint64_t>(sec < 0 ? 0 : sec), 10);
  *p++ = '.';
  p = put_decimal(p, static_cast<std::uint64_t>(rem / 1000), 6);
  *p++ = ')';
  *p++ = ' ';
  const std::string_view iface = f.interface_name();
  std::memcpy(p, iface.data(), iface.size());
  p += iface.size();
  *p++ = ' ';
  if (f.error) {
    p = put_hex(p, f.id | kCandumpErrorFlag, 8);
  } else {
    p = f.extended ? put_hex(p, f.id, 8) : put_hex(p, f.id, 3);
  }
  *p++ = '#';
  if (f.remote && !f.fd) {
    *p++ = 'R';
    if (f.length > 0) *p++ = kHex[f.length & 0xF];
    if (f.length == 8 && f.raw_dlc > 8) *p++ = '_', *p++ = kHex[f.raw_dlc & 0xF];
  } else {
    if (f.fd) *p++ = '#', *p++ = kHex[(f.brs ? 1 : 0) | (f.esi ? 2 : 0)];
    const std::size_t n = f.fd ? f.length : (f.length > 8 ? 8 : f.length);
    for (std::size_t k = 0; k < n; ++k) p = put_hex(p, f.data[k], 2);
    if (!f.fd && n == 8 && f.raw_dlc > 8) *p++ = '_', *p++ = kHex[f.raw_dlc & 0xF];
  }
  *p++ = '\n';
  return static_cast<std::size_t>(p - out.data());
}

}  // namespace toolpose::can
