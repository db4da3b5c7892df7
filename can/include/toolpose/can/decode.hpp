#pragma once
/// Decoding DBC signals from frame payloads. Pure functions: a signal and bytes in, values out.
///
/// Bit layout: Intel (little endian) signals take `length` bits upward from the start bit, bit i
/// being bit i % 8 of byte i / 8. Motorola (big endian) signals start at their most significant
/// bit and continue downward in DBC's sawtooth numbering: after bit 8·k (the lowest of byte k)
/// comes bit 8·(k+1) + 7 (the highest of the next byte).

#include <bit>
#include <cstdint>
#include <span>
#include <vector>

#include "toolpose/can/dbc.hpp"

namespace toolpose::can {

enum class DecodeStatus {
  ok,
  too_short,    ///< the payload has fewer bytes than the signal needs
  not_present,  ///< a multiplexed signal whose multiplexor value selects another group
};

// The small decoding functions are inline: they run for every signal of every frame.

/// The raw bits of a Motorola signal, or of an Intel one wider than one 64-bit window.
std::uint64_t extract_raw_bitwise(const Signal& signal, std::span<const std::uint8_t> payload);

/// The raw bits of a signal (unsigned, right-aligned). The payload must hold
/// signal.required_bytes bytes.
inline std::uint64_t extract_raw(const Signal& s, std::span<const std::uint8_t> p) {
  const unsigned first_byte = s.start_bit / 8u;
  const unsigned first_bit = s.start_bit % 8u;
  if (s.byte_order != ByteOrder::intel || first_bit + s.length > 64)
    return extract_raw_bitwise(s, p);
  // The bytes an Intel signal touches, little-endian into one word, then shifted and masked.
  const unsigned bytes = (first_bit + s.length + 7u) / 8u;
  std::uint64_t word = 0;
  for (unsigned k = 0; k < bytes; ++k) word |= std::uint64_t{p[first_byte + k]} << (8u * k);
  const std::uint64_t raw = word >> first_bit;
  return s.length == 64 ? raw : raw & ((std::uint64_t{1} << s.length) - 1);
}

/// Raw bits as the signal's integer: sign-extended for signed signals.
inline std::int64_t raw_as_integer(const Signal& s, std::uint64_t raw) {
  if (s.value_type != ValueType::signed_integer || s.length == 64) {
    return static_cast<std::int64_t>(raw);
  }
  const std::uint64_t sign = std::uint64_t{1} << (s.length - 1);
  return static_cast<std::int64_t>((raw ^ sign) - sign);  // two's-complement sign extension
}

/// The physical value: factor · raw + offset, with raw read as unsigned, two's-complement
/// signed, IEEE float or double. A factor written as 1/n (0.0001) divides by n, so that
/// 368424 · 0.0001 is 36.8424 exactly as printed.
inline double physical_value(const Signal& s, std::uint64_t raw) {
  double v = 0;
  switch (s.value_type) {
    case ValueType::unsigned_integer:
      v = static_cast<double>(raw);
      break;
    case ValueType::signed_integer:
      v = static_cast<double>(raw_as_integer(s, raw));
      break;
    case ValueType::float32:
      v = std::bit_cast<float>(static_cast<std::uint32_t>(raw));
      break;
    case ValueType::float64:
      v = std::bit_cast<double>(raw);
      break;
  }
  return (s.factor_divisor != 0 ? v / s.factor_divisor : v * s.factor) + s.offset;
}

/// n when `factor` is the double nearest 1/n for a whole n up to 10^12 (0.1, 0.0001, ...), else
/// 0: dividing by n gives 123456 · 0.0001 as 12.3456 rather than 12.345600000000001.
double exact_divisor(double factor);

/// The inverse of physical_value: the raw bits for a physical value, rounded to the nearest
/// step and saturated to the signal's integer range. Throws std::invalid_argument for NaN.
std::uint64_t raw_from_physical(const Signal& signal, double physical);

/// Writes raw bits into the payload at the signal's position (the inverse of extract_raw).
void insert_raw(const Signal& signal, std::uint64_t raw, std::span<std::uint8_t> payload);

struct SignalValue {
  const Signal* signal = nullptr;
  std::uint64_t raw = 0;
  double value = 0;
  bool out_of_range = false;
  const std::string* label = nullptr;  ///< the value description, if any
};

/// Whether a multiplexed signal is present: every selector up its chain (a cascaded multiplexor
/// is itself selected) has one of the values that select the signal below it.
inline DecodeStatus selected(const Message& m, const Signal& s, std::span<const std::uint8_t> p) {
  for (const Signal* cur = &s; cur->selector >= 0;) {
    const Signal& mux = m.signals[static_cast<std::size_t>(cur->selector)];
    if (p.size() < mux.required_bytes) return DecodeStatus::too_short;
    const std::int64_t v = raw_as_integer(mux, extract_raw(mux, p));
    bool in = false;
    for (const MuxRange& r : cur->selected_on) in = in || (v >= r.low && v <= r.high);
    if (!in) return DecodeStatus::not_present;
    cur = &mux;
  }
  return DecodeStatus::ok;
}

/// Decodes one signal of a message. Checks the length, and for multiplexed signals that their
/// multiplexors select them.
inline DecodeStatus decode_signal(const Message& m, const Signal& s,
                                  std::span<const std::uint8_t> p, SignalValue& out) {
  if (s.selector >= 0) {
    if (const DecodeStatus st = selected(m, s, p); st != DecodeStatus::ok) return st;
  }
  if (p.size() < s.required_bytes) return DecodeStatus::too_short;
  out.signal = &s;
  out.raw = extract_raw(s, p);
  out.value = physical_value(s, out.raw);
  out.out_of_range = s.out_of_range(out.value);
  out.label = s.values.empty() ? nullptr : s.label_for(raw_as_integer(s, out.raw));
  return DecodeStatus::ok;
}

/// Decodes every signal present in the payload into `out` (cleared first). Returns too_short when
/// any present signal needs more bytes than the payload has (the others are still decoded).
DecodeStatus decode_message(const Message& message, std::span<const std::uint8_t> payload,
                            std::vector<SignalValue>& out);

}  // namespace toolpose::can
