#pragma once
/// Decoding DBC signals from frame payloads. Pure functions: a signal and bytes in, values out.
///
/// Bit layout: Intel (little endian) signals take `length` bits upward from the start bit, bit i
/// being bit i % 8 of byte i / 8. Motorola (big endian) signals start at their most significant
/// bit and continue downward in DBC's sawtooth numbering: after bit 8·k (the lowest of byte k)
/// comes bit 8·(k+1) + 7 (the highest of the next byte).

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

/// The raw bits of a signal (unsigned, right-aligned). The payload must hold
/// signal.required_bytes bytes.
std::uint64_t extract_raw(const Signal& signal, std::span<const std::uint8_t> payload);

/// Raw bits as the signal's integer: sign-extended for signed signals.
std::int64_t raw_as_integer(const Signal& signal, std::uint64_t raw);

/// The physical value: factor · raw + offset, with raw read as unsigned, two's-complement
/// signed, IEEE float or double.
double physical_value(const Signal& signal, std::uint64_t raw);

/// The inverse of physical_value: the raw bits for a physical value, rounded to the nearest
/// step and saturated to the signal's integer range.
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

/// Decodes one signal of a message. Checks the length, and for multiplexed signals the
/// multiplexor's value.
DecodeStatus decode_signal(const Message& message, const Signal& signal,
                           std::span<const std::uint8_t> payload, SignalValue& out);

/// Decodes every signal present in the payload into `out` (cleared first). Returns too_short when
/// any present signal needs more bytes than the payload has (the others are still decoded).
DecodeStatus decode_message(const Message& message, std::span<const std::uint8_t> payload,
                            std::vector<SignalValue>& out);

}  // namespace toolpose::can
