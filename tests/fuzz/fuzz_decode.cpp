// libFuzzer: signal decoding of a random DBC against a random frame. The input is the DBC text,
// a NUL byte, then up to 64 payload bytes. Decoding never reads past the payload (ASan) and
// flags short frames.
#include <cstdint>
#include <cstring>
#include <string_view>
#include <vector>

#include "toolpose/can/dbc.hpp"
#include "toolpose/can/decode.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace toolpose::can;
  const auto* nul = static_cast<const std::uint8_t*>(std::memchr(data, 0, size));
  if (!nul) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data),
                              static_cast<std::size_t>(nul - data));
  std::size_t n = size - static_cast<std::size_t>(nul - data) - 1;
  if (n > 64) n = 64;
  // An exact-size heap copy, so that any read past the payload is caught.
  std::vector<std::uint8_t> payload(nul + 1, nul + 1 + n);
  try {
    const Database db = parse_dbc(text, "fuzz.dbc");
    std::vector<SignalValue> out;
    for (const Message& m : db.messages) {
      decode_message(m, payload, out);
      for (const Signal& s : m.signals) {
        std::vector<std::uint8_t> buf(s.required_bytes, 0);
        insert_raw(s, raw_from_physical(s, 1.5), buf);
        (void)extract_raw(s, buf);
      }
    }
  } catch (const DbcError&) {
  }
  return 0;
}
