#include "toolpose/can/time_format.hpp"

#include <charconv>

#include "toolpose/can/frame.hpp"

namespace toolpose::can {
namespace {

// Howard Hinnant's civil_from_days: the proleptic Gregorian date of a day count since 1970-01-01.
void civil_from_days(std::int64_t z, std::int64_t& y, unsigned& m, unsigned& d) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const unsigned doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  y = static_cast<std::int64_t>(yoe) + era * 400;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  d = doy - (153 * mp + 2) / 5 + 1;
  m = mp < 10 ? mp + 3 : mp - 9;
  y += m <= 2;
}

char* digits(char* p, std::uint64_t v, int width) {
  for (int k = width - 1; k >= 0; --k) {
    p[k] = static_cast<char>('0' + v % 10);
    v /= 10;
  }
  return p + width;
}

}  // namespace

std::size_t format_iso_time(std::int64_t ns, std::span<char> out) {
  std::int64_t sec = ns / 1'000'000'000;
  std::int64_t frac = ns % 1'000'000'000;
  if (frac < 0) {
    frac += 1'000'000'000;
    --sec;
  }
  std::int64_t days = sec / 86400;
  std::int64_t rem = sec % 86400;
  if (rem < 0) {
    rem += 86400;
    --days;
  }
  std::int64_t y;
  unsigned m, d;
  civil_from_days(days, y, m, d);
  char* p = out.data();
  p = digits(p, static_cast<std::uint64_t>(y < 0 ? 0 : y), 4);
  *p++ = '-';
  p = digits(p, m, 2);
  *p++ = '-';
  p = digits(p, d, 2);
  *p++ = 'T';
  p = digits(p, static_cast<std::uint64_t>(rem / 3600), 2);
  *p++ = ':';
  p = digits(p, static_cast<std::uint64_t>(rem / 60 % 60), 2);
  *p++ = ':';
  p = digits(p, static_cast<std::uint64_t>(rem % 60), 2);
  *p++ = '.';
  p = digits(p, static_cast<std::uint64_t>(frac / 1000), 6);
  *p++ = 'Z';
  return static_cast<std::size_t>(p - out.data());
}

std::string iso_time(std::int64_t ns) {
  char buf[kIsoTimeLength];
  return std::string(buf, format_iso_time(ns, buf));
}

void append_json_time(std::string& out, std::int64_t ns) {
  if (ns == kNoTimestamp) {
    out += "null";
    return;
  }
  char buf[kIsoTimeLength];
  out += '"';
  out.append(buf, format_iso_time(ns, buf));
  out += '"';
}

void append_json_timestamp(std::string& out, std::int64_t ns) {
  if (ns == kNoTimestamp) {
    out += "null";
    return;
  }
  char buf[24];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, ns);
  out.append(buf, static_cast<std::size_t>(end - buf));
}

}  // namespace toolpose::can
