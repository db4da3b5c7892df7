#include "toolpose/can/eds.hpp"

#include <cstdint>

#include "read_file.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>

namespace toolpose::can {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

bool hex_digit(char c) {
  return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
}

std::optional<std::uint32_t> parse_hex(std::string_view s) {
  if (s.empty() || !std::all_of(s.begin(), s.end(), hex_digit)) return std::nullopt;
  std::uint32_t v = 0;
  std::from_chars(s.data(), s.data() + s.size(), v, 16);
  return v;
}

// "1A00" → (0x1A00, 0, false); "1a00sub01" → (0x1A00, 1, true); nullopt for other names.
struct ObjectName {
  std::uint16_t index;
  std::uint8_t sub;
  bool with_sub;
};
std::optional<ObjectName> object_section(std::string_view name) {
  if (name.size() < 4) return std::nullopt;
  const auto index = parse_hex(name.substr(0, 4));
  if (!index) return std::nullopt;
  if (name.size() == 4) return ObjectName{static_cast<std::uint16_t>(*index), 0, false};
  const std::string rest = lower(name.substr(4));
  if (rest.rfind("sub", 0) != 0 || rest.size() < 4 || rest.size() > 5) return std::nullopt;
  const auto sub = parse_hex(std::string_view(rest).substr(3));
  if (!sub) return std::nullopt;
  return ObjectName{static_cast<std::uint16_t>(*index), static_cast<std::uint8_t>(*sub), true};
}

std::int64_t parse_term(std::string_view t, unsigned node_id) {
  if (lower(t) == "$nodeid") return node_id;
  if (t.empty()) throw std::invalid_argument("a term is missing");
  int base = 10;
  std::string_view digits = t;
  if (digits.size() > 2 && digits[0] == '0' && (digits[1] == 'x' || digits[1] == 'X')) {
    base = 16;
    digits.remove_prefix(2);
  } else if (digits.size() > 1 && digits[0] == '0') {
    base = 8;
    digits.remove_prefix(1);
  }
  std::uint64_t v = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v, base);
  if (ec == std::errc::result_out_of_range ||
      (ec == std::errc() && v > static_cast<std::uint64_t>(INT64_MAX)))
    throw std::invalid_argument("'" + std::string(t) + "' is too large");
  if (ec != std::errc() || end != digits.data() + digits.size()) {
    throw std::invalid_argument("'" + std::string(t) + "' is not a number" +
                                (base == 8 ? " (a leading 0 means octal)" : ""));
  }
  return static_cast<std::int64_t>(v);
}

}  // namespace

std::int64_t eds_number(std::string_view text, unsigned node_id) {
  text = trim(text);
  if (text.empty()) throw std::invalid_argument("empty value");
  std::int64_t total = 0;
  int sign = 1;
  bool expect_term = true;
  std::size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (c == ' ' || c == '\t') {
      ++i;
      continue;
    }
    if (c == '+' || c == '-') {
      if (expect_term && c == '-' && i == 0) {
        sign = -1;
        ++i;
        continue;
      }
      if (expect_term)
        throw std::invalid_argument("'" + std::string(text) + "': a term is missing");
      sign = c == '-' ? -1 : 1;
      expect_term = true;
      ++i;
      continue;
    }
    if (!expect_term) throw std::invalid_argument("'" + std::string(text) + "': expected + or -");
    std::size_t j = i;
    while (j < text.size() && text[j] != '+' && text[j] != '-' && text[j] != ' ' && text[j] != '\t')
      ++j;
    const std::int64_t term = parse_term(text.substr(i, j - i), node_id);
    // The sum of the terms must fit: 0x7FFFFFFFFFFFFFFF+1 is refused, never wrapped.
    if (sign > 0 ? __builtin_add_overflow(total, term, &total)
                 : __builtin_sub_overflow(total, term, &total)) {
      throw std::invalid_argument("'" + std::string(text) + "' is too large");
    }
    expect_term = false;
    i = j;
  }
  if (expect_term) throw std::invalid_argument("'" + std::string(text) + "': a term is missing");
  return total;
}

std::optional<unsigned> canopen_type_bits(std::uint16_t code) {
  switch (static_cast<CanopenType>(code)) {
    case CanopenType::boolean:
      return 1;
    case CanopenType::integer8:
    case CanopenType::unsigned8:
      return 8;
    case CanopenType::integer16:
    case CanopenType::unsigned16:
      return 16;
    case CanopenType::integer24:
    case CanopenType::unsigned24:
      return 24;
    case CanopenType::integer32:
    case CanopenType::unsigned32:
    case CanopenType::real32:
      return 32;
    case CanopenType::integer40:
    case CanopenType::unsigned40:
      return 40;
    case CanopenType::integer48:
    case CanopenType::unsigned48:
      return 48;
    case CanopenType::integer56:
    case CanopenType::unsigned56:
      return 56;
    case CanopenType::integer64:
    case CanopenType::unsigned64:
    case CanopenType::real64:
      return 64;
  }
  return std::nullopt;
}

bool canopen_type_signed(CanopenType t) {
  switch (t) {
    case CanopenType::integer8:
    case CanopenType::integer16:
    case CanopenType::integer24:
    case CanopenType::integer32:
    case CanopenType::integer40:
    case CanopenType::integer48:
    case CanopenType::integer56:
    case CanopenType::integer64:
      return true;
    default:
      return false;
  }
}

std::string canopen_type_name(std::uint16_t code) {
  static constexpr std::pair<CanopenType, const char*> kNames[] = {
      {CanopenType::boolean, "BOOLEAN"},       {CanopenType::integer8, "INTEGER8"},
      {CanopenType::integer16, "INTEGER16"},   {CanopenType::integer32, "INTEGER32"},
      {CanopenType::unsigned8, "UNSIGNED8"},   {CanopenType::unsigned16, "UNSIGNED16"},
      {CanopenType::unsigned32, "UNSIGNED32"}, {CanopenType::real32, "REAL32"},
      {CanopenType::integer24, "INTEGER24"},   {CanopenType::real64, "REAL64"},
      {CanopenType::integer40, "INTEGER40"},   {CanopenType::integer48, "INTEGER48"},
      {CanopenType::integer56, "INTEGER56"},   {CanopenType::integer64, "INTEGER64"},
      {CanopenType::unsigned24, "UNSIGNED24"}, {CanopenType::unsigned40, "UNSIGNED40"},
      {CanopenType::unsigned48, "UNSIGNED48"}, {CanopenType::unsigned56, "UNSIGNED56"},
      {CanopenType::unsigned64, "UNSIGNED64"}};
  for (const auto& [t, name] : kNames) {
    if (static_cast<std::uint16_t>(t) == code) return name;
  }
  // The types a PDO cannot carry, named as CiA 301 does.
  if (code == 0x0009) return "VISIBLE_STRING";
  if (code == 0x000A) return "OCTET_STRING";
  if (code == 0x000B) return "UNICODE_STRING";
  if (code == 0x000C) return "TIME_OF_DAY";
  if (code == 0x000D) return "TIME_DIFFERENCE";
  if (code == 0x000F) return "DOMAIN";
  char buf[8];
  std::snprintf(buf, sizeof buf, "0x%04X", code);
  return buf;
}

const EdsEntry* EdsSection::find(std::string_view key_lower) const {
  auto it = entries.find(key_lower);
  return it == entries.end() ? nullptr : &it->second;
}

const EdsSection* EdsFile::find_object(std::uint16_t index, std::uint8_t sub) const {
  auto it = objects.find(EdsFile::object_key(index, sub, true));
  if (it == objects.end() && sub == 0) it = objects.find(EdsFile::object_key(index, 0, false));
  return it == objects.end() ? nullptr : &it->second;
}

namespace {

std::string section_label(std::uint16_t index, std::uint8_t sub, bool with_sub) {
  char buf[16];
  if (with_sub) {
    std::snprintf(buf, sizeof buf, "[%04Xsub%X]", index, sub);
  } else {
    std::snprintf(buf, sizeof buf, "[%04X]", index);
  }
  return buf;
}

// The object's section, or an error naming the one that is missing (sub-objects of a record
// are [IIIIsubS]; a plain variable is [IIII]).
const EdsSection& require_object(const EdsFile& eds, std::uint16_t index, std::uint8_t sub,
                                 std::string_view why) {
  if (const EdsSection* s = eds.find_object(index, sub)) return *s;
  throw EdsError(eds.source + ": " + section_label(index, sub, sub != 0) + ": missing section (" +
                 std::string(why) + ")");
}

}  // namespace

std::int64_t EdsFile::integer_in(std::uint16_t index, std::uint8_t sub, unsigned node_id,
                                 std::int64_t lowest, std::int64_t highest,
                                 std::string_view what) const {
  const std::int64_t v = integer(index, sub, node_id);
  if (v >= lowest && v <= highest) return v;
  const EdsSection& s = require_object(*this, index, sub, "needed for its value");
  const EdsEntry* e = s.find("parametervalue");
  if (!e) e = s.find("defaultvalue");
  throw EdsError(source + ":" + std::to_string(e->line) + ": [" + s.name + "] " +
                 std::string(what) + " " + std::to_string(v) + " is out of range (" +
                 std::to_string(lowest) + " to " + std::to_string(highest) + ")");
}

std::int64_t EdsFile::integer(std::uint16_t index, std::uint8_t sub, unsigned node_id) const {
  const EdsSection& s = require_object(*this, index, sub, "needed for its value");
  const EdsEntry* e = s.find("parametervalue");
  const char* key = "ParameterValue";
  if (!e) {
    e = s.find("defaultvalue");
    key = "DefaultValue";
  }
  if (!e) throw EdsError(source + ": [" + s.name + "]: no ParameterValue or DefaultValue");
  try {
    return eds_number(e->value, node_id);
  } catch (const std::invalid_argument& err) {
    throw EdsError(source + ":" + std::to_string(e->line) + ": [" + s.name + "] " + key + ": " +
                   err.what());
  }
}

std::uint16_t EdsFile::data_type(std::uint16_t index, std::uint8_t sub) const {
  const EdsSection& s = require_object(*this, index, sub, "a mapped object");
  const EdsEntry* e = s.find("datatype");
  if (!e) throw EdsError(source + ": [" + s.name + "]: no DataType");
  try {
    const std::int64_t v = eds_number(e->value, 0);
    if (v < 0 || v > 0xFFFF) throw std::invalid_argument("out of range");
    return static_cast<std::uint16_t>(v);
  } catch (const std::invalid_argument& err) {
    throw EdsError(source + ":" + std::to_string(e->line) + ": [" + s.name +
                   "] DataType: " + err.what());
  }
}

EdsFile parse_eds(std::string_view text, const std::string& source_name) {
  EdsFile eds;
  eds.source = source_name;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  EdsSection* current = nullptr;
  unsigned line_no = 0;
  auto fail = [&](const std::string& why) -> void {
    throw EdsError(source_name + ":" + std::to_string(line_no) + ": " + why);
  };
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view raw =
        text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    const std::string_view line = trim(raw);
    if (line.empty() || line[0] == ';' || line[0] == '#') continue;
    if (line[0] == '[') {
      const std::size_t close = line.find(']');
      if (close == std::string_view::npos) fail("section name without ']'");
      if (!trim(line.substr(close + 1)).empty() && trim(line.substr(close + 1))[0] != ';')
        fail("text after the section name");
      const std::string_view name = trim(line.substr(1, close - 1));
      if (name.empty()) fail("empty section name");
      EdsSection section;
      section.name = std::string(name);
      section.line = line_no;
      if (const auto obj = object_section(name)) {
        const auto [it, fresh] =
            eds.objects.emplace(EdsFile::object_key(obj->index, obj->sub, obj->with_sub), section);
        if (!fresh) {
          fail("[" + std::string(name) + "] is the same object as [" + it->second.name +
               "] on line " + std::to_string(it->second.line));
        }
        current = &it->second;
      } else {
        const auto [it, fresh] = eds.sections.emplace(lower(name), section);
        if (!fresh) {
          fail("section [" + std::string(name) + "] again (first on line " +
               std::to_string(it->second.line) + ")");
        }
        current = &it->second;
      }
      continue;
    }
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos) fail("expected [Section], Key=Value or a ; comment");
    const std::string_view key = trim(line.substr(0, eq));
    if (key.empty()) fail("an entry without a name");
    if (!current) fail("entry '" + std::string(key) + "' before the first [section]");
    const auto [it, fresh] = current->entries.emplace(
        lower(key), EdsEntry{std::string(trim(line.substr(eq + 1))), line_no});
    if (!fresh) {
      fail("[" + current->name + "] " + std::string(key) + " again (first on line " +
           std::to_string(it->second.line) + ")");
    }
  }
  return eds;
}

EdsFile load_eds_file(const std::string& path) {
  std::string text;
  if (!detail::read_whole_file(path, text)) {
    throw EdsError(path + ": cannot open EDS/DCF file: " + std::strerror(errno));
  }
  return parse_eds(text, path);
}

PdoEntry pdo_entry(std::uint32_t value) {
  PdoEntry e;
  e.index = static_cast<std::uint16_t>(value >> 16);
  e.sub = static_cast<std::uint8_t>(value >> 8);
  e.bits = static_cast<std::uint8_t>(value);
  if (e.bits == 0) throw std::invalid_argument("a mapping entry of length 0");
  e.dummy = e.index >= 0x0001 && e.index <= 0x0007;
  if (e.dummy) e.data_type = e.index;
  return e;
}

unsigned Tpdo::bits() const {
  unsigned n = 0;
  for (const PdoEntry& e : mapping) n += e.bits;
  return n;
}

namespace {

// Sub 0 of a mapping record: the number of mapped objects. Written without a value (node-canopen
// writes "Max sub-index" so, the count following from the sub-objects present), it is the highest
// sub-index the file has for the record.
std::int64_t mapping_count(const EdsFile& eds, std::uint16_t map, unsigned node_id) {
  const EdsSection* sub0 = eds.find_object(map, 0);
  if (sub0->find("parametervalue") || sub0->find("defaultvalue"))
    return eds.integer(map, 0, node_id);
  std::int64_t count = 0;
  for (unsigned k = 1; k <= 64; ++k)
    if (eds.find_object(map, static_cast<std::uint8_t>(k))) count = k;
  return count;
}

}  // namespace

std::vector<Tpdo> eds_tpdos(const EdsFile& eds, unsigned node_id) {
  std::vector<Tpdo> out;
  for (unsigned n = 0; n < 4; ++n) {
    const auto comm = static_cast<std::uint16_t>(0x1800 + n);
    const auto map = static_cast<std::uint16_t>(0x1A00 + n);
    const bool has_comm = eds.find_object(comm, 1) != nullptr;
    const bool has_map = eds.find_object(map, 0) != nullptr;
    if (!has_comm && !has_map) continue;  // the device has fewer TPDOs
    if (!has_comm) require_object(eds, comm, 1, "the COB-ID of a TPDO whose mapping is given");
    const auto cob =
        static_cast<std::uint32_t>(eds.integer_in(comm, 1, node_id, 0, 0xFFFFFFFF, "COB-ID"));
    if (cob & 0x80000000u) continue;  // not valid: the PDO is not sent
    Tpdo p;
    p.number = n + 1;
    p.extended = (cob & 0x20000000u) != 0;
    p.cob_id = cob & (p.extended ? 0x1FFFFFFFu : 0x7FFu);
    if (eds.find_object(comm, 2)) {
      const std::int64_t t = eds.integer(comm, 2, node_id);
      if (t < 0 || t > 255) {
        throw EdsError(eds.source + ": " + section_label(comm, 2, true) + ": transmission type " +
                       std::to_string(t) + " is not 0–255");
      }
      p.transmission_type = static_cast<std::uint8_t>(t);
    }
    if (!has_map) require_object(eds, map, 0, "the mapping of a valid TPDO");
    const std::int64_t count = mapping_count(eds, map, node_id);
    if (count < 0 || count > 64) {
      throw EdsError(eds.source + ": " + section_label(map, 0, true) + ": " +
                     std::to_string(count) + " mapping entries (0–64)");
    }
    unsigned bits = 0;
    for (std::int64_t k = 1; k <= count; ++k) {
      const auto sub = static_cast<std::uint8_t>(k);
      const std::string where = eds.source + ": " + section_label(map, sub, true);
      if (!eds.find_object(map, sub)) {
        throw EdsError(where + ": missing section (TPDO" + std::to_string(p.number) + " maps " +
                       std::to_string(count) + " entries)");
      }
      PdoEntry e;
      try {
        e = pdo_entry(static_cast<std::uint32_t>(
            eds.integer_in(map, sub, node_id, 0, 0xFFFFFFFF, "mapping entry")));
      } catch (const std::invalid_argument& err) {
        throw EdsError(where + ": " + err.what());
      }
      if (!e.dummy) {
        e.data_type = eds.data_type(e.index, e.sub);
        const auto type_bits = canopen_type_bits(e.data_type);
        if (!type_bits) {
          throw EdsError(where + ": maps " + canopen_object_name(e.index, e.sub) +
                         " of data type " + canopen_type_name(e.data_type) +
                         ", which is not a basic type a PDO can carry");
        }
        if (*type_bits != e.bits &&
            e.data_type != static_cast<std::uint16_t>(CanopenType::boolean)) {
          throw EdsError(where + ": maps " + canopen_object_name(e.index, e.sub) + " with " +
                         std::to_string(e.bits) + " bits, but it is " +
                         canopen_type_name(e.data_type) + " (" + std::to_string(*type_bits) +
                         " bits)");
        }
      }
      bits += e.bits;
      if (bits > 64) {
        throw EdsError(where + ": the mapping reaches " + std::to_string(bits) +
                       " bits: a PDO holds at most 64");
      }
      p.mapping.push_back(e);
    }
    out.push_back(std::move(p));
  }
  return out;
}

std::optional<CommissionedNode> commissioned_node(const EdsFile& eds) {
  const auto section = eds.sections.find("devicecomissioning");
  if (section == eds.sections.end()) return std::nullopt;
  const EdsEntry* e = section->second.find("nodeid");
  if (!e || lower(e->value).find("$nodeid") != std::string::npos) return std::nullopt;
  const std::string where =
      eds.source + ":" + std::to_string(e->line) + ": [DeviceComissioning] NodeID";
  std::int64_t id = 0;
  try {
    id = eds_number(e->value, 0);
  } catch (const std::invalid_argument& err) {
    throw EdsError(where + ": " + err.what());
  }
  if (id < 1 || id > 127)
    throw EdsError(where + " is " + std::to_string(id) + ", not a node id 1-127");
  return CommissionedNode{static_cast<unsigned>(id), e->line};
}

unsigned eds_node_id(const EdsFile& eds, std::optional<unsigned> given, std::string_view given_as) {
  const std::optional<CommissionedNode> dcf = commissioned_node(eds);
  if (dcf && given && *given != dcf->id) {
    throw EdsError(eds.source + ":" + std::to_string(dcf->line) +
                   ": [DeviceComissioning] NodeID is " + std::to_string(dcf->id) + ", but " +
                   std::string(given_as) + " " + std::to_string(*given));
  }
  return given ? *given : dcf ? dcf->id : 1;
}

std::string canopen_object_name(std::uint16_t index, std::uint8_t sub) {
  char buf[16];
  if (sub == 0) {
    std::snprintf(buf, sizeof buf, "0x%04X", index);
  } else {
    std::snprintf(buf, sizeof buf, "0x%04Xsub%X", index, sub);  // hex, as EDS sections
  }
  return buf;
}

std::optional<std::pair<std::uint16_t, std::uint8_t>> parse_canopen_object(std::string_view text) {
  if (text.size() >= 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X'))
    text.remove_prefix(2);
  const auto obj = object_section(text);
  if (!obj) return std::nullopt;
  return std::pair{obj->index, obj->sub};
}

}  // namespace toolpose::can
