#pragma once
/// A DBC database (the CAN world's signal description format) and its importer.
///
/// Supported: VERSION, NS_, BS_, BU_ (continued on indented lines), BO_ (extended ids by bit 31),
/// SG_ with multiplexing — `M` (a multiplexor), `m<n>` (selected when the multiplexor is n),
/// `m<n>M` (both: a cascaded multiplexor), a bare `m` (the multiplexor of a message without `M`)
/// and extended multiplexing, SG_MUL_VAL_ (which multiplexor selects a signal, on which value
/// ranges; several multiplexors in one message) — CM_ for the database, nodes, messages and
/// signals, VAL_ and VAL_TABLE_, BA_DEF_ / BA_DEF_DEF_ / BA_ (kept as text; the long names
/// SystemMessageLongSymbol and SystemSignalLongSymbol become the names), SIG_VALTYPE_ (IEEE float
/// and double). Other sections (BO_TX_BU_, EV_, SIG_GROUP_, ...) are skipped up to their closing
/// ';'. A file that ends where only the last ';' is missing loads (with a warning).
/// Text that is not UTF-8 is read as Windows-1252, the code page most DBC editors write, so that
/// every name, unit and comment is UTF-8 ("ä" stays "ä").
/// Errors name the file, line and column; warnings (Database::warnings) say what loads but is
/// suspect: references to undefined messages or signals, signals that overlap in a message or
/// reach past its declared length. A signal name used twice in one message is an error.
/// Ids above 0x7FF without the extended flag (bit 31) are taken as extended, as several tools
/// write them; Vector's VECTOR__INDEPENDENT_SIG_MSG (0xC0000000: id 0x40000000 with the extended
/// flag; signals that are on no bus) is kept but matches no frame.

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace toolpose::can {

/// A DBC file that cannot be used: what() is `FILE:LINE:COLUMN: reason`.
class DbcError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class ByteOrder {
  intel,     ///< `@1`: little endian; the start bit is the least significant bit
  motorola,  ///< `@0`: big endian; the start bit is the most significant bit, in DBC's
             ///< sawtooth numbering (bit 7 of byte 0 is bit 7, bit 0 of byte 0 is bit 0, bit 7
             ///< of byte 1 is bit 15, ...)
};

enum class ValueType { unsigned_integer, signed_integer, float32, float64 };

/// none: always present; multiplexor: selects other signals and is itself always present (`M`);
/// multiplexed: present when its selector has one of its values (`m<n>`, `m<n>M`, SG_MUL_VAL_).
enum class MuxRole { none, multiplexor, multiplexed };

/// Selector values, inclusive: `m3` is {3, 3}; SG_MUL_VAL_ `2-5` is {2, 5}.
struct MuxRange {
  std::int64_t low;
  std::int64_t high;
};

struct ValueDescription {
  std::int64_t value;
  std::string label;
};

struct Signal {
  std::string name;
  std::uint16_t start_bit = 0;
  std::uint16_t length = 1;  ///< bits, 1–64
  ByteOrder byte_order = ByteOrder::intel;
  ValueType value_type = ValueType::unsigned_integer;
  double factor = 1;
  double offset = 0;
  double minimum = 0;  ///< with maximum: [0|0] means no range given
  double maximum = 0;
  std::string unit;
  std::vector<std::string> receivers;
  MuxRole mux = MuxRole::none;
  std::int64_t mux_value = 0;  ///< for multiplexed signals: the n of m<n>
  bool selects = false;        ///< a multiplexor (M, m<n>M, bare m): other signals depend on it
  int selector = -1;           ///< multiplexed: the index in its message of the signal selecting it
  std::vector<MuxRange> selected_on;  ///< multiplexed: the selector values that select it
  /// The name in SG_ when a long name (BA_ "SystemSignalLongSymbol") replaced it, else empty.
  std::string short_name;
  std::string comment;
  std::vector<ValueDescription> values;  ///< sorted by value
  std::map<std::string, std::string, std::less<>> attributes;
  /// Bytes a frame must have to hold the signal (computed on load).
  std::uint16_t required_bytes = 1;
  /// When the factor is 1/n for a whole n (0.1, 0.0001, ...): n, so that decoding divides by n
  /// and 123456 · 0.0001 prints as 12.3456 rather than 12.345600000000001. 0 otherwise.
  double factor_divisor = 0;

  /// The label for a raw value, if the signal has one.
  const std::string* label_for(std::int64_t raw) const;
  /// True when a range is given and the physical value lies outside it.
  bool out_of_range(double physical) const {
    if (minimum == 0 && maximum == 0) return false;
    return physical < minimum || physical > maximum;
  }
};

struct Message {
  std::uint32_t id = 0;  ///< without the extended flag
  bool extended = false;
  std::string name;
  std::uint32_t size = 0;  ///< declared length in bytes
  std::string transmitter;
  std::vector<Signal> signals;
  std::string comment;
  std::map<std::string, std::string, std::less<>> attributes;
  int multiplexor = -1;    ///< index of the (first) top-level multiplexor signal, −1 if none
  std::string short_name;  ///< the name in BO_ when a long name replaced it, else empty

  /// By name, or by the short name of a signal that has a long one.
  const Signal* find_signal(std::string_view name) const;
};

struct AttributeDefinition {
  std::string object;  ///< "", "BU_", "BO_", "SG_" or "EV_"
  std::string name;
  std::string type;  ///< the definition's text after the name, e.g. `INT 0 10000`
  std::string default_value;
};

struct Database {
  std::string version;
  std::vector<std::string> nodes;
  std::vector<Message> messages;
  std::string comment;
  std::map<std::string, std::string, std::less<>> node_comments;
  std::map<std::string, std::vector<ValueDescription>, std::less<>> value_tables;
  std::vector<AttributeDefinition> attribute_definitions;
  std::map<std::string, std::string, std::less<>> attributes;  ///< database-level BA_
  /// `LINE:COLUMN: what` for what loads but is suspect: references to messages or signals the
  /// file never defines (ignored, but not silently), signals that overlap or reach past their
  /// message's length, a missing last ';', text read as Windows-1252.
  std::vector<std::string> warnings;

  /// The message with this id, or nullptr.
  const Message* find_message(std::uint32_t id, bool extended) const;
  /// By name, or by the short name of a message that has a long one.
  const Message* find_message(std::string_view name) const;
};

/// Text as UTF-8: valid UTF-8 as it is (without a byte-order mark), anything else read as
/// Windows-1252. `converted` tells which.
std::string dbc_text_as_utf8(std::string_view text, bool& converted);

/// The offset of the first byte of `text` that is not part of a valid UTF-8 sequence (a NUL byte
/// counts as invalid: C parsers would stop there), or std::string_view::npos.
std::size_t first_invalid_utf8(std::string_view text);

/// Parses DBC text; `source_name` names it in errors. Throws DbcError.
Database parse_dbc(std::string_view text, const std::string& source_name);

/// Reads and parses a DBC file. Throws DbcError (also when it cannot be read).
Database load_dbc_file(const std::string& path);

/// The default layout of the embedded machine (examples/mill-turn.dbc, compiled in).
const Database& default_dbc();
std::string_view default_dbc_text();

}  // namespace toolpose::can
