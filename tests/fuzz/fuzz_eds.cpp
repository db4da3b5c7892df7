// libFuzzer: the EDS/DCF reader and the TPDO layouts it gives. Any text either loads or fails with
// an EdsError naming the file; the TPDOs of a loaded file fit a CAN frame, and laid out as a
// database (when their COB-IDs allow) every frame decodes without reading past its bytes.
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "toolpose/can/canopen.hpp"
#include "toolpose/can/decode.hpp"
#include "toolpose/can/eds.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace toolpose::can;
  if (size < 1) return 0;
  const unsigned node = 1 + data[0] % 127;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    const EdsFile eds = parse_eds(text, "fuzz.eds");
    const std::vector<Tpdo> pdos = eds_tpdos(eds, node);
    for (const Tpdo& p : pdos) {
      if (p.bits() > 64 || p.number < 1 || p.number > 4) std::abort();
    }
    CanopenBus bus;
    bus.nodes.push_back({node, "", "", pdos});
    try {
      const Database db = pdo_database(bus);
      std::vector<SignalValue> values;
      for (const Message& m : db.messages) {
        if (m.size > 8) std::abort();
        const std::vector<std::uint8_t> payload(m.size, 0xA5);
        if (decode_message(m, payload, values) != DecodeStatus::ok) std::abort();
      }
    } catch (const std::invalid_argument&) {  // a PDO on a protocol COB-ID
    }
  } catch (const EdsError& e) {
    if (std::string_view(e.what()).substr(0, 8) != "fuzz.eds") std::abort();
  }
  // The protocol frames from the same bytes.
  CanFrame f;
  f.id = data[0] * 8u;
  f.length = static_cast<std::uint8_t>(std::min<std::size_t>(size - 1, 8));
  std::copy(data + 1, data + 1 + f.length, f.data.begin());
  (void)classify_canopen(f, 0x80);
  (void)decode_emcy(f.payload());
  (void)decode_nmt(f.payload());
  if (f.length >= 2)
    (void)cia402_state_name(cia402_state(static_cast<std::uint16_t>(f.data[0] | f.data[1] << 8)));
  return 0;
}
