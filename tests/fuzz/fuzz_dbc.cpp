// libFuzzer: the DBC importer. Any text either loads or fails with a DbcError naming line and
// column; a loaded database keeps its invariants.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "toolpose/can/dbc.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace toolpose::can;
  try {
    const Database db =
        parse_dbc(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.dbc");
    for (const Message& m : db.messages) {
      if (m.multiplexor >= static_cast<int>(m.signals.size())) std::abort();
      for (const Signal& s : m.signals) {
        if (s.length < 1 || s.length > 64 || s.required_bytes < 1 || s.required_bytes > 64)
          std::abort();
      }
    }
  } catch (const DbcError& e) {
    if (std::string_view(e.what()).substr(0, 9) != "fuzz.dbc:") std::abort();
  }
  return 0;
}
