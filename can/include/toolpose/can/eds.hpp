#pragma once
/// CANopen device descriptions: EDS and DCF files (CiA 306), and the transmit PDOs they lay out.
///
/// Grammar (an INI dialect; the parser is eds.cpp):
///
///     file     := line*                       lines end in LF or CRLF; a UTF-8 BOM is skipped
///     line     := blank | comment | section | entry
///     comment  := ';' anything                (also '#', which some tools write)
///     section  := '[' name ']'                 e.g. [FileInfo], [MandatoryObjects], [1A00],
///                                              [1a00sub1], [1A00sub01], [2000SUBA]
///     entry    := key '=' value                blanks around key and value are ignored
///
/// - Section and entry names are case-insensitive (`DefaultValue`, `defaultvalue`). An object
///   section is four hex digits (the index), optionally followed by `sub` and one or two hex
///   digits (the sub-index: `sub1` and `sub01` are the same). Other sections are kept by name.
/// - Numbers are decimal, hex (`0x1A`) or octal (leading `0`), optionally negative; a value may be
///   a `$NODEID` expression: terms joined by `+` or `-`, one of which may be `$NODEID`
///   (`$NODEID+0x180`, `0x180 + $NODEID`). DCF files give `ParameterValue`, which wins over
///   `DefaultValue`.
/// - Errors name the file and where: `FILE:LINE: reason` for the text, `FILE: [SECTION] ENTRY:
///   reason` for the objects. A section or an entry written twice is an error (which one would a
///   drive use?).

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace toolpose::can {

/// An EDS/DCF file that cannot be used: what() names the file and the section and entry.
class EdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// CiA 301 data type codes (object DataType entries; 0x0001–0x001B, as far as PDOs use them).
enum class CanopenType : std::uint16_t {
  boolean = 0x0001,
  integer8 = 0x0002,
  integer16 = 0x0003,
  integer32 = 0x0004,
  unsigned8 = 0x0005,
  unsigned16 = 0x0006,
  unsigned32 = 0x0007,
  real32 = 0x0008,
  integer24 = 0x0010,
  real64 = 0x0011,
  integer40 = 0x0012,
  integer48 = 0x0013,
  integer56 = 0x0014,
  integer64 = 0x0015,
  unsigned24 = 0x0016,
  unsigned40 = 0x0018,
  unsigned48 = 0x0019,
  unsigned56 = 0x001A,
  unsigned64 = 0x001B,
};

/// The size in bits of a basic data type, nullopt for codes that are not one (strings, domains,
/// records, unknown codes).
std::optional<unsigned> canopen_type_bits(std::uint16_t code);
bool canopen_type_signed(CanopenType t);
/// "INTEGER32", "UNSIGNED16", ...; "0xNNNN" for other codes.
std::string canopen_type_name(std::uint16_t code);

struct EdsEntry {
  std::string value;  ///< as written, without surrounding blanks
  unsigned line = 0;
};

/// One section of the file.
struct EdsSection {
  std::string name;  ///< as written between the brackets
  unsigned line = 0;
  std::map<std::string, EdsEntry, std::less<>> entries;  ///< keys lower-cased
  const EdsEntry* find(std::string_view key_lower) const;
};

struct EdsFile {
  std::string source;  ///< the file name, for errors
  /// Object sections by object_key(): a record's own section ([1A00]) and its sub-objects
  /// ([1A00sub0], ...) are apart; a variable is written without `sub` ([6064]).
  std::map<std::uint32_t, EdsSection> objects;
  static std::uint32_t object_key(std::uint16_t index, std::uint8_t sub, bool with_sub) {
    return static_cast<std::uint32_t>(index) << 16 | (with_sub ? 0x100u | sub : 0u);
  }
  /// Every other section, by lower-cased name.
  std::map<std::string, EdsSection, std::less<>> sections;

  /// Sub-object `sub` ([IIIIsubS]); for sub 0 also a variable's own section ([IIII]).
  const EdsSection* find_object(std::uint16_t index, std::uint8_t sub) const;
  /// The object's value: ParameterValue (DCF) when given, else DefaultValue, with `$NODEID`
  /// resolved to `node_id`. Throws EdsError naming the section when the object or both entries
  /// are missing, or the value is not a number.
  std::int64_t integer(std::uint16_t index, std::uint8_t sub, unsigned node_id) const;
  /// integer(), which must lie in [lowest, highest]: else EdsError naming the file, its line,
  /// the section, `what` and the range (a COB-ID or mapping entry of −1 is refused, not read
  /// as 0xFFFFFFFF).
  std::int64_t integer_in(std::uint16_t index, std::uint8_t sub, unsigned node_id,
                          std::int64_t lowest, std::int64_t highest, std::string_view what) const;
  /// The object's DataType code; throws EdsError when missing.
  std::uint16_t data_type(std::uint16_t index, std::uint8_t sub) const;
};

/// Parses EDS/DCF text; `source_name` names it in errors. Throws EdsError.
EdsFile parse_eds(std::string_view text, const std::string& source_name);
/// Reads and parses an EDS/DCF file. Throws EdsError (also when it cannot be read).
EdsFile load_eds_file(const std::string& path);

/// A number as EDS files write them, `$NODEID` (any case) taking `node_id`. Throws
/// std::invalid_argument saying what is wrong.
std::int64_t eds_number(std::string_view text, unsigned node_id);

/// One entry of a PDO mapping (0xIIIISSLL): the object and its length; a dummy entry (index
/// 0x0001–0x0007, a data type) fills bits without carrying an object.
struct PdoEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t bits = 0;
  std::uint16_t data_type = 0;  ///< of the mapped object; for a dummy, the index itself
  bool dummy = false;
};

/// A transmit PDO: its communication parameters (0x1800 + n − 1) and mapping (0x1A00 + n − 1).
struct Tpdo {
  unsigned number = 1;       ///< 1-based: TPDO1 is 0x1800/0x1A00
  std::uint32_t cob_id = 0;  ///< the 11- or 29-bit identifier
  bool extended = false;     ///< COB-ID bit 29: a 29-bit identifier
  std::uint8_t transmission_type = 255;
  std::vector<PdoEntry> mapping;
  unsigned bits() const;  ///< the mapped length
  /// Synchronous: sent after every n-th SYNC (transmission types 1–240) or acyclic (0).
  bool synchronous() const { return transmission_type <= 240; }
};

/// A mapping entry from its 32-bit value. Throws std::invalid_argument for length 0.
PdoEntry pdo_entry(std::uint32_t value);

/// The valid transmit PDOs of 0x1800–0x1803 / 0x1A00–0x1A03 for node `node_id`: COB-ID (sub 1)
/// bit 31 set means not valid (left out), bit 30 (no RTR) is ignored. Data types come from the
/// mapped objects' DataType entries. Throws EdsError naming the section and entry: a missing
/// mapping entry, a mapping over 64 bits, a mapped object the file lacks or whose type is not a
/// basic one, a length that does not match the type.
std::vector<Tpdo> eds_tpdos(const EdsFile& eds, unsigned node_id);

/// The node id a DCF was commissioned for ([DeviceComissioning] NodeID) and the line saying it.
struct CommissionedNode {
  unsigned id = 1;
  unsigned line = 0;
};
/// Nullopt for a file without one (an EDS) or one written as `$NODEID` (a template). Throws
/// EdsError naming the line when the value is not a node id 1–127.
std::optional<CommissionedNode> commissioned_node(const EdsFile& eds);

/// The node id to read `eds` for: `given` when there is one, else a DCF's commissioned node, else
/// 1. A `given` id that contradicts the DCF's is most likely the wrong file: EdsError "FILE:LINE:
/// [DeviceComissioning] NodeID is 2, but <given_as> 3".
unsigned eds_node_id(const EdsFile& eds, std::optional<unsigned> given, std::string_view given_as);

/// The object name used at the interface: "0x6064" for sub 0, "0x2000sub1" otherwise (the
/// sub-index in hex, as in EDS section names: "0x2000subA" is sub 10).
std::string canopen_object_name(std::uint16_t index, std::uint8_t sub);
/// Parses "0x6064", "6064", "0x2000sub1", "0x2000sub01"; nullopt when it is not one.
std::optional<std::pair<std::uint16_t, std::uint8_t>> parse_canopen_object(std::string_view text);

}  // namespace toolpose::can
