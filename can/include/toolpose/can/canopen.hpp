#pragma once
/// CANopen (CiA 301) and the drive profile CiA 402 as far as a bus monitor needs them: the nodes'
/// transmit PDOs laid out as a signal database, and the protocol frames — NMT commands, SYNC,
/// EMCY, heartbeat — decoded from bytes (docs/interface.md, "CANopen drives"). Pure: frames in,
/// values out.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "toolpose/can/dbc.hpp"
#include "toolpose/can/eds.hpp"
#include "toolpose/can/frame.hpp"

namespace toolpose::can {

/// One node of the bus: its id and transmit PDOs (from its EDS/DCF, or listed in the machine file).
struct CanopenNode {
  unsigned id = 1;       ///< 1–127
  std::string eds;       ///< the EDS/DCF file as the machine file names it, empty when listed
  std::string eds_path;  ///< that file, resolved against the machine file's folder
  std::vector<Tpdo> tpdos;
};

struct CanopenBus {
  std::uint32_t sync_cob_id = 0x080;
  double heartbeat_timeout_ms = 500;
  std::vector<CanopenNode> nodes;  ///< sorted by id
  const CanopenNode* find_node(unsigned id) const;
};

/// The data types of the CiA 402 objects a `tpdo` list may map without an EDS: 0x6041
/// UNSIGNED16, 0x6061 INTEGER8, 0x6064 INTEGER32, 0x606C INTEGER32, 0x6077 INTEGER16 (sub 0).
std::optional<CanopenType> cia402_known_type(std::uint16_t index, std::uint8_t sub);

/// Attribute of each PDO message of pdo_database(): the node id, as decimal text.
inline constexpr std::string_view kNodeAttribute = "CANopenNode";

/// The bus's TPDOs as a database: one message "TPDO<n>" per PDO (n its number in the node, 1 for
/// 0x1800), transmitter "node<id>", attribute kNodeAttribute, the mapped length as size; one
/// signal per mapped object, named canopen_object_name(), little-endian at its place in the
/// mapping (dummy entries leave their bits unnamed), signed for INTEGERn, IEEE for REAL32/64.
/// Throws std::invalid_argument when two PDOs share a COB-ID or a PDO's COB-ID is a protocol one
/// (NMT, SYNC, EMCY, heartbeat).
Database pdo_database(const CanopenBus& bus);
/// The node of a message of pdo_database(), 0 for other messages.
unsigned pdo_node(const Message& message);
/// A message's name where names must be unique: "node2.TPDO1" for a PDO of pdo_database() (every
/// node has a TPDO1), else the name.
std::string message_label(const Message& message);

enum class CanopenKind { nmt, sync, emcy, heartbeat, sdo, other };

/// What a frame is by its COB-ID on the predefined connection set: NMT (0x000), SYNC (the bus's
/// COB-ID), EMCY (0x081–0x0FF), heartbeat/boot-up (0x701–0x77F), SDO (0x581–0x5FF, 0x601–0x67F),
/// else other (PDOs are matched by the database, since their COB-IDs are configurable). Remote
/// and error frames and extended ids are other. `node` is set for EMCY, heartbeat and SDO.
struct CanopenFrame {
  CanopenKind kind = CanopenKind::other;
  unsigned node = 0;
};
CanopenFrame classify_canopen(const CanFrame& frame, std::uint32_t sync_cob_id);

/// NMT states as the heartbeat reports them.
enum class NmtState : std::uint8_t {
  boot_up = 0x00,
  stopped = 0x04,
  operational = 0x05,
  pre_operational = 0x7F,
  unknown = 0xFF,
};
/// "operational", "pre-operational", "stopped", "boot-up", "unknown".
std::string_view nmt_state_name(NmtState s);
/// The state a heartbeat byte reports (bit 7, the toggle bit of node guarding, is ignored).
NmtState nmt_state_of(std::uint8_t heartbeat_byte);

/// An NMT command (COB-ID 0x000): byte 0 the command, byte 1 the node (0 = all nodes).
struct NmtCommand {
  std::uint8_t command = 0;  ///< 0x01 start, 0x02 stop, 0x80 pre-operational, 0x81 reset node,
                             ///< 0x82 reset communication
  unsigned node = 0;
  /// "start", "stop", "enter_pre_operational", "reset_node", "reset_communication", or "0xNN".
  std::string name() const;
  /// The NMT state the command puts a node in, unknown for resets (the node boots up again).
  NmtState resulting_state() const;
};
std::optional<NmtCommand> decode_nmt(std::span<const std::uint8_t> data);

/// An emergency message: error code (0x0000: error reset), error register, vendor bytes.
struct Emcy {
  std::uint16_t code = 0;
  std::uint8_t error_register = 0;
  std::array<std::uint8_t, 5> vendor{};
};
/// Nullopt when the frame is not 8 bytes long (CiA 301 fixes it); an empty frame is nullopt too.
std::optional<Emcy> decode_emcy(std::span<const std::uint8_t> data);

/// The CiA 402 state machine's states, decoded from the statusword (0x6041).
enum class Cia402State : std::uint8_t {
  not_ready_to_switch_on,
  switch_on_disabled,
  ready_to_switch_on,
  switched_on,
  operation_enabled,
  quick_stop_active,
  fault_reaction_active,
  fault,
  unknown,  ///< a bit pattern CiA 402 does not define
};
Cia402State cia402_state(std::uint16_t statusword);
/// The snake_case name: "operation_enabled", ...
std::string_view cia402_state_name(Cia402State s);
/// A statusword that shows the state (the lowest bits of its pattern; bit 9 "remote" set for the
/// states a running drive is in), for simulators.
std::uint16_t cia402_statusword(Cia402State s);

/// "0x0637"-style hex text of `width` digits.
std::string hex_text(std::uint32_t v, int width);

}  // namespace toolpose::can
