#pragma once
// What a whole DBC file says about one message, worked out once it is read: which multiplexor
// selects each signal, long names, and the layout checks. Private to the DBC parser.

#include <cstddef>
#include <cstdint>
#include <string>

#include "toolpose/can/dbc.hpp"

namespace toolpose::can::dbc_detail {

/// Where findings about signal k of a message go (the parser places them at its line).
struct MessageIssues {
  virtual ~MessageIssues() = default;
  virtual void warn(std::size_t signal, const std::string& why) = 0;
  [[noreturn]] virtual void fail(std::size_t signal, const std::string& why) = 0;
};

// Calls f(bit) for every bit of the signal, numbered as DBC numbers them (bit i is bit i % 8 of
// byte i / 8): Intel upward from the start bit, Motorola down the sawtooth from its MSB.
template <class F>
void for_each_bit(const Signal& s, F&& f) {
  int pos = s.start_bit;
  for (int k = 0; k < s.length; ++k) {
    f(pos);
    if (s.byte_order == ByteOrder::intel) {
      ++pos;
    } else {
      pos = (pos % 8 == 0) ? pos + 15 : pos - 1;
    }
  }
}

// The bytes a frame needs for the signal; false when it does not fit in 64.
inline bool signal_layout(const Signal& s, std::uint16_t& required_bytes) {
  int last_byte = 0;
  for_each_bit(s, [&](int bit) { last_byte = std::max(last_byte, bit / 8); });
  if (last_byte >= 64) return false;
  required_bytes = static_cast<std::uint16_t>(last_byte + 1);
  return true;
}

/// Selectors of `m<n>` signals without SG_MUL_VAL_, cycle check, long names, unique names, then
/// warnings for shared bits and signals past the message's length.
void resolve_message(Message& m, MessageIssues& issues);

}  // namespace toolpose::can::dbc_detail
