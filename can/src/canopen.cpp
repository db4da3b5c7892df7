#include "toolpose/can/canopen.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace toolpose::can {

const CanopenNode* CanopenBus::find_node(unsigned id) const {
  for (const CanopenNode& n : nodes) {
    if (n.id == id) return &n;
  }
  return nullptr;
}

std::optional<CanopenType> cia402_known_type(std::uint16_t index, std::uint8_t sub) {
  if (sub != 0) return std::nullopt;
  switch (index) {
    case 0x6041:
      return CanopenType::unsigned16;
    case 0x6061:
      return CanopenType::integer8;
    case 0x6064:
    case 0x606C:
      return CanopenType::integer32;
    case 0x6077:
      return CanopenType::integer16;
    default:
      return std::nullopt;
  }
}

std::string hex_text(std::uint32_t v, int width) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", width, v);
  return buf;
}

namespace {

bool protocol_cob_id(std::uint32_t id, std::uint32_t sync_cob_id) {
  return id == 0 || id == sync_cob_id || (id >= 0x081 && id <= 0x0FF) ||
         (id >= 0x701 && id <= 0x77F);
}

}  // namespace

Database pdo_database(const CanopenBus& bus) {
  Database db;
  db.version = "CANopen TPDOs";
  for (const CanopenNode& node : bus.nodes) {
    db.nodes.push_back("node" + std::to_string(node.id));
    for (const Tpdo& pdo : node.tpdos) {
      const std::string what = "node " + std::to_string(node.id) + " TPDO" +
                               std::to_string(pdo.number) + " (COB-ID " + hex_text(pdo.cob_id, 3) +
                               ")";
      if (!pdo.extended && protocol_cob_id(pdo.cob_id, bus.sync_cob_id)) {
        throw std::invalid_argument(what +
                                    ": the COB-ID is the bus's NMT, SYNC, EMCY or heartbeat");
      }
      if (const Message* other = db.find_message(pdo.cob_id, pdo.extended)) {
        throw std::invalid_argument(what + ": the COB-ID is also " + other->transmitter + " " +
                                    other->name);
      }
      Message m;
      m.id = pdo.cob_id;
      m.extended = pdo.extended;
      m.name = "TPDO" + std::to_string(pdo.number);
      m.transmitter = "node" + std::to_string(node.id);
      m.attributes[std::string(kNodeAttribute)] = std::to_string(node.id);
      unsigned bit = 0;
      for (const PdoEntry& e : pdo.mapping) {
        if (!e.dummy) {
          Signal s;
          s.name = canopen_object_name(e.index, e.sub);
          s.start_bit = static_cast<std::uint16_t>(bit);
          s.length = e.bits;
          s.byte_order = ByteOrder::intel;
          const auto type = static_cast<CanopenType>(e.data_type);
          s.value_type = type == CanopenType::real32   ? ValueType::float32
                         : type == CanopenType::real64 ? ValueType::float64
                         : canopen_type_signed(type)   ? ValueType::signed_integer
                                                       : ValueType::unsigned_integer;
          s.required_bytes = static_cast<std::uint16_t>((bit + e.bits + 7) / 8);
          s.receivers.push_back("Vector__XXX");
          if (m.find_signal(s.name)) {
            throw std::invalid_argument(what + ": maps " + s.name + " twice");
          }
          m.signals.push_back(std::move(s));
        }
        bit += e.bits;
      }
      m.size = (bit + 7) / 8;
      db.messages.push_back(std::move(m));
    }
  }
  return db;
}

unsigned pdo_node(const Message& message) {
  auto it = message.attributes.find(kNodeAttribute);
  if (it == message.attributes.end()) return 0;
  return static_cast<unsigned>(std::stoul(it->second));
}

std::string message_label(const Message& message) {
  const unsigned node = pdo_node(message);
  return node ? "node" + std::to_string(node) + "." + message.name : message.name;
}

CanopenFrame classify_canopen(const CanFrame& frame, std::uint32_t sync_cob_id) {
  CanopenFrame c;
  if (frame.error || frame.extended) return c;
  const std::uint32_t id = frame.id;
  if (frame.remote) return c;  // node guarding requests: not read
  if (id == 0) {
    c.kind = CanopenKind::nmt;
  } else if (id == sync_cob_id) {
    c.kind = CanopenKind::sync;
  } else if (id >= 0x081 && id <= 0x0FF) {
    c.kind = CanopenKind::emcy;
    c.node = id - 0x080;
  } else if (id >= 0x701 && id <= 0x77F) {
    c.kind = CanopenKind::heartbeat;
    c.node = id - 0x700;
  } else if ((id >= 0x581 && id <= 0x5FF) || (id >= 0x601 && id <= 0x67F)) {
    c.kind = CanopenKind::sdo;
    c.node = id & 0x7F;
  }
  return c;
}

std::string_view nmt_state_name(NmtState s) {
  switch (s) {
    case NmtState::boot_up:
      return "boot-up";
    case NmtState::stopped:
      return "stopped";
    case NmtState::operational:
      return "operational";
    case NmtState::pre_operational:
      return "pre-operational";
    case NmtState::unknown:
      break;
  }
  return "unknown";
}

NmtState nmt_state_of(std::uint8_t heartbeat_byte) {
  switch (heartbeat_byte & 0x7F) {
    case 0x00:
      return NmtState::boot_up;
    case 0x04:
      return NmtState::stopped;
    case 0x05:
      return NmtState::operational;
    case 0x7F:
      return NmtState::pre_operational;
    default:
      return NmtState::unknown;
  }
}

std::string NmtCommand::name() const {
  switch (command) {
    case 0x01:
      return "start";
    case 0x02:
      return "stop";
    case 0x80:
      return "enter_pre_operational";
    case 0x81:
      return "reset_node";
    case 0x82:
      return "reset_communication";
    default:
      return hex_text(command, 2);
  }
}

NmtState NmtCommand::resulting_state() const {
  switch (command) {
    case 0x01:
      return NmtState::operational;
    case 0x02:
      return NmtState::stopped;
    case 0x80:
      return NmtState::pre_operational;
    default:
      return NmtState::unknown;
  }
}

std::optional<NmtCommand> decode_nmt(std::span<const std::uint8_t> data) {
  if (data.size() != 2) return std::nullopt;
  return NmtCommand{data[0], data[1]};
}

std::optional<Emcy> decode_emcy(std::span<const std::uint8_t> data) {
  if (data.size() != 8) return std::nullopt;
  Emcy e;
  e.code = static_cast<std::uint16_t>(data[0] | data[1] << 8);
  e.error_register = data[2];
  std::copy(data.begin() + 3, data.end(), e.vendor.begin());
  return e;
}

Cia402State cia402_state(std::uint16_t sw) {
  // CiA 402-2, statusword bits 0–3, 5, 6 (the table of the device control state machine).
  if ((sw & 0x4F) == 0x00) return Cia402State::not_ready_to_switch_on;
  if ((sw & 0x4F) == 0x40) return Cia402State::switch_on_disabled;
  if ((sw & 0x6F) == 0x21) return Cia402State::ready_to_switch_on;
  if ((sw & 0x6F) == 0x23) return Cia402State::switched_on;
  if ((sw & 0x6F) == 0x27) return Cia402State::operation_enabled;
  if ((sw & 0x6F) == 0x07) return Cia402State::quick_stop_active;
  if ((sw & 0x4F) == 0x0F) return Cia402State::fault_reaction_active;
  if ((sw & 0x4F) == 0x08) return Cia402State::fault;
  return Cia402State::unknown;
}

std::string_view cia402_state_name(Cia402State s) {
  switch (s) {
    case Cia402State::not_ready_to_switch_on:
      return "not_ready_to_switch_on";
    case Cia402State::switch_on_disabled:
      return "switch_on_disabled";
    case Cia402State::ready_to_switch_on:
      return "ready_to_switch_on";
    case Cia402State::switched_on:
      return "switched_on";
    case Cia402State::operation_enabled:
      return "operation_enabled";
    case Cia402State::quick_stop_active:
      return "quick_stop_active";
    case Cia402State::fault_reaction_active:
      return "fault_reaction_active";
    case Cia402State::fault:
      return "fault";
    case Cia402State::unknown:
      break;
  }
  return "unknown";
}

std::uint16_t cia402_statusword(Cia402State s) {
  // Bit 4 (voltage enabled) and bit 9 (remote) as a drive under control shows them.
  switch (s) {
    case Cia402State::not_ready_to_switch_on:
      return 0x0000;
    case Cia402State::switch_on_disabled:
      return 0x0240;
    case Cia402State::ready_to_switch_on:
      return 0x0231;
    case Cia402State::switched_on:
      return 0x0233;
    case Cia402State::operation_enabled:
      return 0x0237;
    case Cia402State::quick_stop_active:
      return 0x0217;
    case Cia402State::fault_reaction_active:
      return 0x021F;
    case Cia402State::fault:
      return 0x0218;
    case Cia402State::unknown:
      break;
  }
  return 0xFFFF;
}

}  // namespace toolpose::can
