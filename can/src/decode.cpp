#include "toolpose/can/decode.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace toolpose::can {

double exact_divisor(double factor) {
  if (!(factor > 0) || factor >= 1) return 0;
  const double n = std::nearbyint(1 / factor);
  return n <= 1e12 && 1 / n == factor ? n : 0;
}

std::uint64_t extract_raw_bitwise(const Signal& s, std::span<const std::uint8_t> p) {
  std::uint64_t raw = 0;
  if (s.byte_order == ByteOrder::intel) {
    // Take the bits byte by byte, least significant first.
    unsigned bit = s.start_bit;
    unsigned got = 0;
    while (got < s.length) {
      const unsigned offset = bit % 8;
      const unsigned take = std::min(8u - offset, s.length - got);
      const std::uint64_t chunk = (p[bit / 8] >> offset) & ((1u << take) - 1u);
      raw |= chunk << got;
      got += take;
      bit += take;
    }
  } else {
    int pos = s.start_bit;
    for (unsigned k = 0; k < s.length; ++k) {
      raw = (raw << 1) | ((p[pos / 8] >> (pos % 8)) & 1u);
      pos = (pos % 8 == 0) ? pos + 15 : pos - 1;
    }
  }
  return s.length == 64 ? raw : raw & ((std::uint64_t{1} << s.length) - 1);
}

std::uint64_t raw_from_physical(const Signal& s, double physical) {
  // NaN has no raw value (casting it to an integer is undefined behaviour).
  if (std::isnan(physical)) throw std::invalid_argument(s.name + ": no raw value for NaN");
  const double shifted = physical - s.offset;
  const double scaled = s.factor_divisor != 0 ? shifted * s.factor_divisor : shifted / s.factor;
  switch (s.value_type) {
    case ValueType::float32:
      return std::bit_cast<std::uint32_t>(static_cast<float>(scaled));
    case ValueType::float64:
      return std::bit_cast<std::uint64_t>(scaled);
    case ValueType::unsigned_integer: {
      // Saturated in integers: 2^n − 1 has no double for n > 53 (it would round up to 2^n,
      // which the field cannot hold). Powers of two are exact, so the comparisons are.
      const std::uint64_t max = s.length == 64 ? UINT64_MAX : (std::uint64_t{1} << s.length) - 1;
      const double r = std::nearbyint(scaled);
      if (r <= 0) return 0;
      if (r >= std::ldexp(1.0, s.length)) return max;
      return std::min(static_cast<std::uint64_t>(r), max);
    }
    case ValueType::signed_integer: {
      const double half = std::ldexp(1.0, s.length - 1);  // exact
      const std::int64_t highest =
          s.length == 64 ? INT64_MAX : (std::int64_t{1} << (s.length - 1)) - 1;
      const std::int64_t lowest = s.length == 64 ? INT64_MIN : -(std::int64_t{1} << (s.length - 1));
      const double r = std::nearbyint(scaled);
      const std::int64_t i = r >= half ? highest
                             : r < -half
                                 ? lowest
                                 : std::clamp(static_cast<std::int64_t>(r), lowest, highest);
      const auto v = static_cast<std::uint64_t>(i);
      return s.length == 64 ? v : v & ((std::uint64_t{1} << s.length) - 1);
    }
  }
  return 0;
}

void insert_raw(const Signal& s, std::uint64_t raw, std::span<std::uint8_t> p) {
  if (s.byte_order == ByteOrder::intel) {
    unsigned bit = s.start_bit;
    for (unsigned k = 0; k < s.length; ++k, ++bit) {
      const std::uint8_t mask = static_cast<std::uint8_t>(1u << (bit % 8));
      p[bit / 8] =
          static_cast<std::uint8_t>((raw >> k) & 1u ? p[bit / 8] | mask : p[bit / 8] & ~mask);
    }
    return;
  }
  int pos = s.start_bit;
  for (unsigned k = 0; k < s.length; ++k) {
    const std::uint8_t mask = static_cast<std::uint8_t>(1u << (pos % 8));
    const bool one = (raw >> (s.length - 1 - k)) & 1u;
    p[pos / 8] = static_cast<std::uint8_t>(one ? p[pos / 8] | mask : p[pos / 8] & ~mask);
    pos = (pos % 8 == 0) ? pos + 15 : pos - 1;
  }
}

DecodeStatus decode_message(const Message& m, std::span<const std::uint8_t> p,
                            std::vector<SignalValue>& out) {
  out.clear();
  DecodeStatus status = DecodeStatus::ok;
  for (const Signal& s : m.signals) {
    SignalValue v;
    const DecodeStatus st = decode_signal(m, s, p, v);
    if (st == DecodeStatus::ok) {
      out.push_back(v);
    } else if (st == DecodeStatus::too_short) {
      status = DecodeStatus::too_short;
    }
  }
  return status;
}

}  // namespace toolpose::can
