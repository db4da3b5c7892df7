#include "toolpose/can/candump.hpp"

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace toolpose::can {
namespace {

// Hex digit values by character, 0xFF for anything else: one load per digit, and one test
// (`> 15`) for the OR of several.
constexpr std::array<std::uint8_t, 256> kHexNibble = [] {
  std::array<std::uint8_t, 256> t{};
  t.fill(0xFF);
  for (int c = '0'; c <= '9'; ++c) t[c] = static_cast<std::uint8_t>(c - '0');
  for (int c = 'A'; c <= 'F'; ++c) t[c] = static_cast<std::uint8_t>(c - 'A' + 10);
  for (int c = 'a'; c <= 'f'; ++c) t[c] = static_cast<std::uint8_t>(c - 'a' + 10);
  return t;
}();

// A hex digit's value, −1 for anything else.
int hex_value(char c) {
  const int v = kHexNibble[static_cast<unsigned char>(c)];
  return v > 15 ? -1 : v;
}

bool is_blank(char c) {
  return c == ' ' || c == '\t';
}

// Linux interface names: printable, no blanks, no '/'.
const char* check_interface(std::string_view name, CanFrame& f) {
  for (char c : name) {
    if (c < 0x21 || c > 0x7E || c == '/')
      return "interface name has a character that is not allowed";
  }
  if (!f.set_interface(name)) return "interface name longer than 15 characters";
  return nullptr;
}
bool is_digit(char c) {
  return c >= '0' && c <= '9';
}

// A cursor over one line. Every parse step returns an error string or nullptr.
struct Cursor {
  std::string_view s;
  std::size_t i = 0;

  bool done() const { return i >= s.size(); }
  char peek(std::size_t ahead = 0) const { return i + ahead < s.size() ? s[i + ahead] : '\0'; }
  void skip_blanks() {
    while (!done() && is_blank(s[i])) ++i;
  }
  // The next run of non-blank characters.
  std::string_view token() {
    const std::size_t start = i;
    while (!done() && !is_blank(s[i])) ++i;
    return s.substr(start, i - start);
  }
};

// Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's days_from_civil).
std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

// Reads `count` digits as a number; false when any is not a digit.
bool fixed_digits(std::string_view s, std::size_t at, std::size_t count, std::int64_t& out) {
  if (at + count > s.size()) return false;
  out = 0;
  for (std::size_t k = 0; k < count; ++k) {
    if (!is_digit(s[at + k])) return false;
    out = out * 10 + (s[at + k] - '0');
  }
  return true;
}

// FRACTION of 6 or 9 digits → nanoseconds.
const char* parse_fraction(std::string_view frac, std::int64_t& ns) {
  if (frac.size() != 6 && frac.size() != 9) {
    return "timestamp needs 6 or 9 fractional digits";
  }
  std::int64_t v;
  if (!fixed_digits(frac, 0, frac.size(), v)) return "timestamp is not a number";
  ns = frac.size() == 6 ? v * 1000 : v;
  return nullptr;
}

// SECONDS '.' FRACTION, the text between the parentheses.
const char* parse_seconds(std::string_view t, std::int64_t& ns) {
  const std::size_t dot = t.find('.');
  if (dot == std::string_view::npos || dot == 0) return "timestamp must be SECONDS.FRACTION";
  if (dot > 10) return "timestamp out of range";
  std::int64_t sec;
  if (!fixed_digits(t, 0, dot, sec)) return "timestamp is not a number";
  if (sec > 9'223'372'035) return "timestamp out of range";  // nanoseconds must fit in 64 bits
  std::int64_t frac_ns;
  if (const char* e = parse_fraction(t.substr(dot + 1), frac_ns)) return e;
  ns = sec * 1'000'000'000 + frac_ns;
  return nullptr;
}

// YYYY-MM-DD HH:MM:SS.FRACTION (candump -tA), taken as UTC.
const char* parse_date_time(std::string_view t, std::int64_t& ns) {
  std::int64_t y, mo, d, h, mi, sec;
  if (t.size() < 20 || t[4] != '-' || t[7] != '-' || t[10] != ' ' || t[13] != ':' || t[16] != ':' ||
      t[19] != '.' || !fixed_digits(t, 0, 4, y) || !fixed_digits(t, 5, 2, mo) ||
      !fixed_digits(t, 8, 2, d) || !fixed_digits(t, 11, 2, h) || !fixed_digits(t, 14, 2, mi) ||
      !fixed_digits(t, 17, 2, sec)) {
    return "date timestamp must be YYYY-MM-DD HH:MM:SS.FRACTION";
  }
  // Nanoseconds since 1970 must fit in 64 bits: years 1970 to 2261.
  if (y < 1970 || y > 2261 || mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 ||
      sec > 60) {
    return "date timestamp out of range";
  }
  std::int64_t frac_ns;
  if (const char* e = parse_fraction(t.substr(20), frac_ns)) return e;
  const std::int64_t days = days_from_civil(y, static_cast<unsigned>(mo), static_cast<unsigned>(d));
  ns = ((days * 24 + h) * 60 + mi) * 60 * 1'000'000'000 + sec * 1'000'000'000 + frac_ns;
  return nullptr;
}

// '(' TIME ')' at the cursor; leaves the cursor after ')'.
const char* parse_time(Cursor& c, std::int64_t& ns, bool allow_date) {
  ++c.i;  // '('
  const std::size_t close = c.s.find(')', c.i);
  if (close == std::string_view::npos) return "missing ')' after timestamp";
  const std::string_view t = c.s.substr(c.i, close - c.i);
  c.i = close + 1;
  if (allow_date && t.size() > 4 && t[4] == '-') return parse_date_time(t, ns);
  return parse_seconds(t, ns);
}

// 3 or 8 hex digits: sets id, extended and error.
const char* parse_id(std::string_view digits, CanFrame& f) {
  if (digits.size() != 3 && digits.size() != 8) return "CAN id must have 3 or 8 hex digits";
  std::uint32_t id = 0;
  for (char ch : digits) {
    const int v = hex_value(ch);
    if (v < 0) return "CAN id is not hexadecimal";
    id = (id << 4) | static_cast<std::uint32_t>(v);
  }
  if (digits.size() == 3) {
    if (id > kMaxStandardId) return "standard CAN id above 7FF";
    f.id = id;
    return nullptr;
  }
  if (id & kCandumpErrorFlag) {
    f.error = true;
    f.id = id & kMaxExtendedId;
    return nullptr;
  }
  if (id > kMaxExtendedId) return "extended CAN id above 1FFFFFFF";
  f.extended = true;
  f.id = id;
  return nullptr;
}

const char* check_lengths(CanFrame& f) {
  if (f.fd) {
    if (f.length > kMaxFdLength) return "more than 64 data bytes in a CAN FD frame";
    if (!is_fd_length(f.length)) {
      return "CAN FD frame length must be 0-8, 12, 16, 20, 24, 32, 48 or 64 bytes";
    }
  } else if (f.length > kMaxClassicLength) {
    return "more than 8 data bytes in a classic frame";
  }
  if (f.error && f.fd) return "error frames cannot be CAN FD";
  return nullptr;
}

// `_` RAWDLC after 8 bytes.
const char* parse_raw_dlc(std::string_view rest, CanFrame& f) {
  if (rest.size() != 2 || rest[0] != '_') return "unexpected text after data";
  const int v = hex_value(rest[1]);
  if (f.length != 8 || v < 9) return "raw DLC _X needs 8 data bytes and a DLC of 9 to F";
  f.raw_dlc = static_cast<std::uint8_t>(v);
  return nullptr;
}

// COMPACT: ID '#' ... as in log files and cansend.
const char* parse_compact(std::string_view s, CanFrame& f) {
  const std::size_t hash = s.find('#');
  if (hash == std::string_view::npos) return "missing '#' after CAN id";
  if (const char* e = parse_id(s.substr(0, hash), f)) return e;
  std::size_t i = hash + 1;
  if (i < s.size() && (s[i] == 'R' || s[i] == 'r')) {
    if (f.error) return "error frames cannot be remote frames";
    f.remote = true;
    ++i;
    if (i < s.size()) {
      const int len = hex_value(s[i]);
      if (len < 0 || len > 8) return "remote frame length must be 0 to 8";
      f.length = static_cast<std::uint8_t>(len);
      ++i;
      if (i < s.size()) return parse_raw_dlc(s.substr(i), f);
    }
    return nullptr;
  }
  if (i < s.size() && s[i] == '#') {
    f.fd = true;
    ++i;
    const int flags = i < s.size() ? hex_value(s[i]) : -1;
    if (flags < 0) return "CAN FD frame needs a flags digit after ##";
    f.brs = (flags & 0x1) != 0;
    f.esi = (flags & 0x2) != 0;
    ++i;
    if (i < s.size() && s[i] == '.') ++i;  // `sep` output puts a '.' after the flags
  }
  const std::size_t max = f.fd ? kMaxFdLength : kMaxClassicLength;
  std::size_t n = 0;
  while (i < s.size()) {
    if (s[i] == '.') {
      ++i;
      continue;
    }
    if (s[i] == '_' && !f.fd) {
      f.length = static_cast<std::uint8_t>(n);
      return parse_raw_dlc(s.substr(i), f);
    }
    if (s[i] == ':' || s[i] == '#') return "CAN XL frames are not supported";
    const int hi = hex_value(s[i]);
    if (hi < 0) return "data is not hexadecimal";
    if (i + 1 >= s.size() || s[i + 1] == '.' || s[i + 1] == '_') {
      return "odd number of hex digits in data";
    }
    const int lo = hex_value(s[i + 1]);
    if (lo < 0) return "data is not hexadecimal";
    if (n == max) {
      return f.fd ? "more than 64 data bytes in a CAN FD frame"
                  : "more than 8 data bytes in a classic frame";
    }
    f.data[n++] = static_cast<std::uint8_t>(hi << 4 | lo);
    i += 2;
  }
  f.length = static_cast<std::uint8_t>(n);
  return check_lengths(f);
}

const char* parse_log_line(Cursor& c, CanFrame& f) {
  if (const char* e = parse_time(c, f.timestamp_ns, false)) return e;
  c.skip_blanks();
  const std::string_view iface = c.token();
  if (iface.empty()) return "missing interface name";
  if (const char* e = check_interface(iface, f)) return e;
  c.skip_blanks();
  const std::string_view compact = c.token();
  if (compact.empty()) return "missing frame after interface name";
  if (const char* e = parse_compact(compact, f)) return e;
  c.skip_blanks();
  const std::string_view tail = c.token();
  if (!tail.empty() && tail != "R" && tail != "T") return "unexpected text after frame";
  c.skip_blanks();
  if (!c.done()) return "unexpected text after frame";
  return nullptr;
}

// After the interface (and optional -x fields): ID LENFIELD PAYLOAD.
const char* parse_human_frame(Cursor& c, CanFrame& f) {
  const std::string_view id = c.token();
  if (id.empty()) return "missing CAN id";
  if (const char* e = parse_id(id, f)) return e;
  c.skip_blanks();
  const std::string_view len_field = c.token();
  std::size_t length = 0;
  if (len_field.size() == 3 && len_field[0] == '[' && len_field[2] == ']' &&
      is_digit(len_field[1])) {
    length = static_cast<std::size_t>(len_field[1] - '0');
  } else if (len_field.size() == 4 && len_field[0] == '[' && len_field[3] == ']' &&
             is_digit(len_field[1]) && is_digit(len_field[2])) {
    f.fd = true;
    length = static_cast<std::size_t>((len_field[1] - '0') * 10 + (len_field[2] - '0'));
  } else if (len_field.size() == 3 && len_field[0] == '{' && len_field[2] == '}' &&
             hex_value(len_field[1]) >= 0) {
    const int dlc = hex_value(len_field[1]);
    length = dlc > 8 ? 8 : static_cast<std::size_t>(dlc);
    if (dlc > 8) f.raw_dlc = static_cast<std::uint8_t>(dlc);
  } else {
    return "expected a length like [4], [12] or {9} after the CAN id";
  }
  if (length > (f.fd ? kMaxFdLength : kMaxClassicLength)) {
    return f.fd ? "more than 64 data bytes in a CAN FD frame"
                : "more than 8 data bytes in a classic frame";
  }
  if (f.fd && !is_fd_length(length)) {
    return "CAN FD frame length must be 0-8, 12, 16, 20, 24, 32, 48 or 64 bytes";
  }
  f.length = static_cast<std::uint8_t>(length);
  c.skip_blanks();
  if (c.s.substr(c.i).starts_with("remote request")) {
    if (f.fd || f.error) return "only classic data frames can be remote requests";
    f.remote = true;
    c.i += 14;
    c.skip_blanks();
    return c.done() ? nullptr : "unexpected text after remote request";
  }
  std::size_t n = 0;
  while (!c.done()) {
    const std::size_t start = c.i;
    const std::string_view t = c.token();
    if (t == "ERRORFRAME" || t.front() == '\'' || t.front() == '`') break;  // -a / error text
    if (t.size() != 2 || hex_value(t[0]) < 0 || hex_value(t[1]) < 0) {
      c.i = start;
      return t.size() == 1 || t.size() == 3 ? "odd number of hex digits in data"
                                            : "data byte is not two hex digits";
    }
    if (n == length) return "more data bytes than the length says";
    f.data[n++] = static_cast<std::uint8_t>(hex_value(t[0]) << 4 | hex_value(t[1]));
    c.skip_blanks();
  }
  if (n != length) return "fewer data bytes than the length says";
  return check_lengths(f);
}

// "(SSS.UUUUUU)": fewer than 10 digits before the '.', as candump -td and -tz print
// (`%03lu.%06lu`; -ta prints ten).
bool is_relative_time(std::string_view s) {
  std::size_t k = 1;
  while (k < s.size() && is_digit(s[k])) ++k;
  return k < s.size() && s[k] == '.' && k - 1 < 10;
}

const char* parse_human_line(Cursor& c, CanFrame& f, bool& has_time) {
  if (c.peek() == '(') {
    if (const char* e = parse_time(c, f.timestamp_ns, true)) return e;
    has_time = true;
    c.skip_blanks();
  }
  const std::string_view iface = c.token();
  if (iface.empty()) return "missing interface name";
  if (const char* e = check_interface(iface, f)) return e;
  c.skip_blanks();
  // candump -x: direction and the FD flags, `RX B E` or `TX - -`.
  if ((c.s.substr(c.i).starts_with("RX ") || c.s.substr(c.i).starts_with("TX "))) {
    c.i += 3;
    c.skip_blanks();
    const char brs = c.peek();
    c.i += 1;
    c.skip_blanks();
    const char esi = c.peek();
    c.i += 1;
    if ((brs != 'B' && brs != '-') || (esi != 'E' && esi != '-')) {
      return "expected the flags 'B'/'-' and 'E'/'-' after RX/TX";
    }
    f.brs = brs == 'B';
    f.esi = esi == 'E';
    c.skip_blanks();
  }
  if (const char* e = parse_human_frame(c, f)) return e;
  // candump prints `- -` for a classic frame: bit rate switch and error state are CAN FD's.
  if (!f.fd && (f.brs || f.esi)) return "the flags 'B' and 'E' belong to CAN FD frames ([NN])";
  return nullptr;
}

// Eight ASCII digits at p as a number, eight at a time in one 64-bit word (the SWAR method of
// simdjson, Lemire 2018): check that every byte is '0'..'9', then combine neighbouring digits,
// pairs and quads by three multiplications. False, with nothing consumed, unless all eight are
// digits.
bool eight_digits(const char* p, std::uint32_t& out) {
  if constexpr (std::endian::native != std::endian::little) return false;  // the digit loop then
  std::uint64_t w;
  std::memcpy(&w, p, 8);
  // A byte is a digit when its high nibble is 3 and adding 6 does not carry into it.
  if (((w & 0xF0F0F0F0F0F0F0F0) | (((w + 0x0606060606060606) & 0xF0F0F0F0F0F0F0F0) >> 4)) !=
      0x3333333333333333) {
    return false;
  }
  w = (w & 0x0F0F0F0F0F0F0F0F) * 2561 >> 8;      // 10·a + b in every 16 bits
  w = (w & 0x00FF00FF00FF00FF) * 6553601 >> 16;  // 100·ab + cd in every 32 bits
  out = static_cast<std::uint32_t>((w & 0x0000FFFF0000FFFF) * 42949672960001 >> 32);
  return true;
}

// The first n ≤ 8 characters at p (eight readable) as digits: the word shifted so that they become
// the low end of an eight-digit number padded with '0's.
bool low_digits(const char* p, int n, std::uint32_t& out) {
  char padded[8] = {'0', '0', '0', '0', '0', '0', '0', '0'};
  std::memcpy(padded + (8 - n), p, static_cast<std::size_t>(n));
  return eight_digits(padded, out);
}

#if defined(__SSE2__)
// SSE2 (every x86-64 CPU; the 16 bytes of a line's parts need no wider vector, so there is
// nothing to choose at run time): the interface name's length among the 16 bytes at p — the
// first byte that is not printable ASCII other than '/' — or 16 when all are.
unsigned name_length_16(const char* p) {
  const __m128i c = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  const __m128i ok = _mm_andnot_si128(_mm_cmpeq_epi8(c, _mm_set1_epi8('/')),
                                      _mm_and_si128(_mm_cmpgt_epi8(c, _mm_set1_epi8(0x20)),
                                                    _mm_cmplt_epi8(c, _mm_set1_epi8(0x7F))));
  const unsigned stops = ~static_cast<unsigned>(_mm_movemask_epi8(ok)) & 0xFFFF;
  return stops ? static_cast<unsigned>(std::countr_zero(stops)) : 16;
}

// Sixteen hex digits at p as eight bytes, in one vector: false (nothing written) unless all
// sixteen are '0'-'9', 'a'-'f' or 'A'-'F'.
bool hex_16(const char* p, std::uint8_t* out) {
  const __m128i c = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  const __m128i digit = _mm_sub_epi8(c, _mm_set1_epi8('0'));
  const __m128i letter = _mm_sub_epi8(_mm_or_si128(c, _mm_set1_epi8(0x20)), _mm_set1_epi8('a'));
  const __m128i zero = _mm_setzero_si128();
  const __m128i is_digit = _mm_cmpeq_epi8(_mm_subs_epu8(digit, _mm_set1_epi8(9)), zero);
  const __m128i is_letter = _mm_cmpeq_epi8(_mm_subs_epu8(letter, _mm_set1_epi8(5)), zero);
  if (_mm_movemask_epi8(_mm_or_si128(is_digit, is_letter)) != 0xFFFF) return false;
  const __m128i v = _mm_or_si128(_mm_and_si128(is_digit, digit),
                                 _mm_and_si128(is_letter, _mm_add_epi8(letter, _mm_set1_epi8(10))));
  // Each 16-bit lane holds a byte's two digits, the high one first (in the lane's low byte).
  const __m128i bytes = _mm_or_si128(_mm_slli_epi16(_mm_and_si128(v, _mm_set1_epi16(0x00FF)), 4),
                                     _mm_srli_epi16(v, 8));
  _mm_storel_epi64(reinterpret_cast<__m128i*>(out), _mm_packus_epi16(bytes, bytes));
  return true;
}
#endif

// The line exactly as `candump -l` writes it — `(SECONDS.FRACTION) IFACE ID#DATA`, single
// spaces, a classic frame with whole data bytes, optionally ` R`/` T` — in one forward pass. Any
// other line (or any error) returns false and goes through the full grammar, which accepts the
// same lines with the same result and words the errors; this only skips the general machinery
// for the common case.
namespace {

// The pieces of a `candump -l` line, each from `p` on (which it advances), false when the text
// is not one. Inlined into parse_plain_log_line: the replay's hot path.

// A run of decimal digits; returns how many. Unsigned, so that an absurdly long run wraps
// harmlessly before the digit count rejects it.
[[gnu::always_inline]] inline std::ptrdiff_t log_digits(const char*& p, const char* end,
                                                        std::uint64_t& v) {
  const char* start = p;
  v = 0;
  std::uint32_t eight;
  while (end - p >= 8 && eight_digits(p, eight)) {
    v = v * 100'000'000 + eight;
    p += 8;
  }
  while (p < end && static_cast<unsigned>(*p - '0') <= 9)
    v = v * 10 + static_cast<unsigned>(*p++ - '0');
  return p - start;
}

// `(SECONDS.FRACTION) `: six or nine digits of fraction.
[[gnu::always_inline]] inline bool log_time(const char*& p, const char* end, CanFrame& f) {
  if (p == end || *p++ != '(') return false;
  std::uint64_t sec, frac;
  const auto sec_digits = log_digits(p, end, sec);
  if (sec_digits < 1 || sec_digits > 10 || sec > 9'223'372'035 || p == end || *p++ != '.')
    return false;
  // The fraction, usually six digits and ')': as "00" and those six, one word at once.
  std::uint32_t six;
  std::int64_t frac_digits;
  if (end - p >= 8 && p[6] == ')' && low_digits(p, 6, six)) {
    frac = six;
    frac_digits = 6;
    p += 6;
  } else {
    frac_digits = log_digits(p, end, frac);
  }
  if ((frac_digits != 6 && frac_digits != 9) || p == end || *p++ != ')') return false;
  f.timestamp_ns =
      static_cast<std::int64_t>(sec * 1'000'000'000 + (frac_digits == 6 ? frac * 1000 : frac));
  return p != end && *p++ == ' ';
}

// The interface's name and the space after it.
[[gnu::always_inline]] inline bool log_interface(const char*& p, const char* end, CanFrame& f) {
  const char* iface = p;
#if defined(__SSE2__)
  if (end - p >= 16) {
    // The name and what ends it in one vector; `f` is all zeros, so only the name is copied.
    const unsigned n = name_length_16(p);
    if (n == 0 || n >= kInterfaceNameSize || p[n] != ' ') return false;
    std::memcpy(f.interface.data(), p, n);
    p += n + 1;
    return true;
  }
#endif
  while (p<end&& * p> 0x20 && *p < 0x7F && *p != '/') ++p;
  if (p == iface || p == end || *p != ' ' ||
      !f.set_interface({iface, static_cast<std::size_t>(p - iface)})) {
    return false;
  }
  ++p;
  return true;
}

// The id and the `#` after it.
[[gnu::always_inline]] inline bool log_id(const char*& p, const char* end, CanFrame& f) {
  const char* id = p;
  std::uint32_t id_value = 0;
  unsigned nibbles = 0;  // OR of every digit's table value: above 15 when one is not hex
  while (p < end && *p != '#') {
    const unsigned v = kHexNibble[static_cast<unsigned char>(*p++)];
    nibbles |= v;
    id_value = id_value << 4 | (v & 0xF);
  }
  if (p == end || nibbles > 15) return false;
  if (p - id == 3 && id_value <= kMaxStandardId) {
    f.id = id_value;  // the common case; parse_id does extended ids, error flags and the checks
  } else if (parse_id({id, static_cast<std::size_t>(p - id)}, f)) {
    return false;
  }
  ++p;  // '#'
  return true;
}

// The data bytes, then the end of the line or ` R` / ` T`.
[[gnu::always_inline]] inline bool log_data(const char*& p, const char* end, CanFrame& f) {
  std::size_t n = 0;
  if (end - p == 16 || (end - p > 16 && p[16] == ' ')) {
    // Eight data bytes, the usual payload: in one straight run.
#if defined(__SSE2__)
    if (!hex_16(p, f.data.data())) return false;
#else
    unsigned bad = 0;
    for (int k = 0; k < 8; ++k) {
      const unsigned hi = kHexNibble[static_cast<unsigned char>(p[2 * k])];
      const unsigned lo = kHexNibble[static_cast<unsigned char>(p[2 * k + 1])];
      bad |= hi | lo;
      f.data[k] = static_cast<std::uint8_t>(hi << 4 | (lo & 0xF));
    }
    if (bad > 15) return false;
#endif
    n = 8;
    p += 16;
  }
  while (p + 1 < end && *p != ' ') {
    const unsigned hi = kHexNibble[static_cast<unsigned char>(p[0])];
    const unsigned lo = kHexNibble[static_cast<unsigned char>(p[1])];
    if ((hi | lo) > 15 || n == kMaxClassicLength) return false;
    f.data[n++] = static_cast<std::uint8_t>(hi << 4 | lo);
    p += 2;
  }
  f.length = static_cast<std::uint8_t>(n);
  if (p == end) return true;
  return end - p == 2 && p[0] == ' ' && (p[1] == 'R' || p[1] == 'T');
}

}  // namespace

bool parse_plain_log_line(std::string_view line, CanFrame& f) {
  const char* p = line.data();
  const char* const end = p + line.size();
  return log_time(p, end, f) && log_interface(p, end, f) && log_id(p, end, f) &&
         log_data(p, end, f);
}

}  // namespace

LineResult parse_candump_line(std::string_view line, CanFrame& frame) {
  while (!line.empty() && (line.back() == '\r' || is_blank(line.back()))) line.remove_suffix(1);
  Cursor c{line};
  c.skip_blanks();
  if (c.done() || c.peek() == '#' || c.s.substr(c.i).starts_with("DROPCOUNT:")) {
    return {LineKind::skipped, {}, false};
  }
  frame = CanFrame{};
  const bool starts_with_time = c.peek() == '(';
  bool has_time = false;
  const char* error = nullptr;
  if (starts_with_time) {
    // Fast path: most lines are exactly what candump -l writes.
    if (c.i == 0 && parse_plain_log_line(line, frame)) return {LineKind::frame, {}, true};
    frame = CanFrame{};
    // A log line has the compact `ID#...` right after the interface; a timestamped human line
    // has an id and a [len] there. Look at what follows the interface to tell them apart.
    Cursor probe = c;
    std::int64_t ignored;
    if (!parse_time(probe, ignored, true)) {
      probe.skip_blanks();
      probe.token();
      probe.skip_blanks();
      const std::string_view next = probe.token();
      probe.skip_blanks();
      const std::string_view after = probe.token();
      // `ID#...`, or a lone token where the frame should be (a log line missing its '#').
      const bool log_like = after.empty() || after == "R" || after == "T";
      if (next.find('#') != std::string_view::npos || log_like) {
        error = parse_log_line(c, frame);
        has_time = true;
        if (!error) return {LineKind::frame, {}, true};
        return {LineKind::malformed, error, true};
      }
    }
  }
  const bool relative = starts_with_time && is_relative_time(c.s.substr(c.i));
  error = parse_human_line(c, frame, has_time);
  if (!has_time) frame.timestamp_ns = kNoTimestamp;
  if (error) return {LineKind::malformed, error, has_time, relative};
  return {LineKind::frame, {}, has_time, relative};
}

}  // namespace toolpose::can
