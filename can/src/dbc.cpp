#include "toolpose/can/dbc.hpp"

#include "dbc_lexer.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace toolpose::embedded {
extern const std::string_view default_dbc;
}

namespace toolpose::can {
namespace {

using namespace dbc_detail;

bool is_section_keyword(std::string_view k) {
  static constexpr std::string_view kKeywords[] = {
      "VERSION", "NS_", "BS_", "BU_", "BO_", "SG_", "CM_", "VAL_", "VAL_TABLE_", "BA_DEF_",
      "BA_DEF_DEF_", "BA_", "SIG_VALTYPE_", "BO_TX_BU_", "SG_MUL_VAL_", "EV_", "ENVVAR_DATA_",
      "SGTYPE_", "SGTYPE_VAL_", "BA_DEF_SGTYPE_", "BA_SGTYPE_", "SIG_TYPE_REF_", "SIG_GROUP_",
      "SIGTYPE_VALTYPE_", "BA_DEF_REL_", "BA_REL_", "BA_DEF_DEF_REL_", "BU_SG_REL_",
      "BU_EV_REL_", "BU_BO_REL_", "CAT_DEF_", "CAT_", "FILTER", "NS_DESC_", "EV_DATA_"};
  return std::find(std::begin(kKeywords), std::end(kKeywords), k) != std::end(kKeywords);
}

constexpr std::uint32_t kExtendedFlag = 0x80000000u;
constexpr std::uint64_t kIndependentSignals = 0xC0000000u;

// Where each bit of a signal lies: the highest byte index it touches.
bool signal_layout(const Signal& s, std::uint16_t& required_bytes) {
  int last_byte = 0;
  if (s.byte_order == ByteOrder::intel) {
    last_byte = (s.start_bit + s.length - 1) / 8;
  } else {
    // Walk the sawtooth from the MSB down to the LSB.
    int pos = s.start_bit;
    for (int k = 1; k < s.length; ++k) {
      pos = (pos % 8 == 0) ? pos + 15 : pos - 1;
    }
    last_byte = std::max(pos / 8, s.start_bit / 8);
  }
  if (last_byte >= 64) return false;
  required_bytes = static_cast<std::uint16_t>(last_byte + 1);
  return true;
}

// n when factor is the double nearest 1/n for a whole n up to 10^12.
double exact_divisor(double factor) {
  if (!(factor > 0) || factor >= 1) return 0;
  const double n = std::nearbyint(1 / factor);
  return n <= 1e12 && 1 / n == factor ? n : 0;
}

class Parser {
 public:
  Parser(std::string_view text, const std::string& source) : lex_(text, source) { advance(); }

  Database parse() {
    while (tok_.kind != Tok::end) statement();
    finish();
    return std::move(db_);
  }

 private:
  [[noreturn]] void fail(const Token& t, const std::string& why) const {
    lex_.fail(t.line, t.column, why);
  }
  [[noreturn]] void unexpected(const std::string& expected) const {
    const std::string got = tok_.kind == Tok::end      ? "end of file"
                            : tok_.kind == Tok::string ? "a string"
                                                       : "'" + std::string(tok_.text) + "'";
    fail(tok_, "expected " + expected + ", got " + got);
  }

  // A reference to something the file never defines: real files have them; keep a note.
  void warn(const Token& t, const std::string& why) {
    db_.warnings.push_back(std::to_string(t.line) + ":" + std::to_string(t.column) + ": " + why);
  }

  void advance() {
    prev_ = tok_;
    tok_ = lex_.next();
  }
  bool at_punct(char c) const { return tok_.kind == Tok::punct && tok_.text[0] == c; }
  bool at_ident(std::string_view k) const { return tok_.kind == Tok::ident && tok_.text == k; }
  void expect_punct(char c) {
    if (!at_punct(c)) unexpected(std::string("'") + c + "'");
    advance();
  }
  std::string ident(const char* what) {
    if (tok_.kind != Tok::ident) unexpected(what);
    std::string s(tok_.text);
    advance();
    return s;
  }
  std::string string_literal(const char* what) {
    if (tok_.kind != Tok::string) unexpected(what);
    std::string s = unescape(tok_.text);
    advance();
    return s;
  }
  double number(const char* what) {
    if (tok_.kind != Tok::number) unexpected(what);
    double v = 0;
    std::string_view t = tok_.text;
    if (!t.empty() && t[0] == '+') t.remove_prefix(1);
    const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (ec != std::errc() || p != t.data() + t.size() || !std::isfinite(v)) {
      fail(tok_, std::string("'") + std::string(tok_.text) + "' is not a valid number");
    }
    advance();
    return v;
  }
  std::uint64_t unsigned_integer(const char* what, std::uint64_t max) {
    if (tok_.kind != Tok::number) unexpected(what);
    std::uint64_t v = 0;
    const auto [p, ec] = std::from_chars(tok_.text.data(), tok_.text.data() + tok_.text.size(), v);
    if (ec != std::errc() || p != tok_.text.data() + tok_.text.size() || v > max) {
      fail(tok_, std::string(what) + " '" + std::string(tok_.text) + "' is out of range");
    }
    advance();
    return v;
  }
  std::int64_t signed_integer(const char* what) {
    if (tok_.kind != Tok::number) unexpected(what);
    std::string_view t = tok_.text;
    if (!t.empty() && t[0] == '+') t.remove_prefix(1);
    std::int64_t v = 0;
    const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (ec != std::errc() || p != t.data() + t.size()) {
      // Some tools write value descriptions as 1.0 or 4294967295 for −1: accept exact doubles.
      double d = 0;
      const auto [p2, ec2] = std::from_chars(t.data(), t.data() + t.size(), d);
      if (ec2 != std::errc() || p2 != t.data() + t.size() || d != std::floor(d) ||
          std::abs(d) > 9.2e18) {
        fail(tok_, std::string(what) + " '" + std::string(tok_.text) + "' is not an integer");
      }
      v = static_cast<std::int64_t>(d);
    }
    advance();
    return v;
  }
  // A message id as written in the file: bit 31 marks an extended id.
  std::pair<std::uint32_t, bool> message_id() {
    const Token at = tok_;
    const std::uint64_t raw = unsigned_integer("a message id", 0xFFFFFFFFu);
    const bool extended = (raw & kExtendedFlag) != 0;
    const std::uint32_t id = static_cast<std::uint32_t>(raw & ~kExtendedFlag);
    if (!extended && id > 0x7FF && id <= 0x1FFFFFFF) {
      // Several tools write 29-bit ids without the flag; take them as extended.
      return {id, true};
    }
    if (id > 0x1FFFFFFF) {
      // Vector's VECTOR__INDEPENDENT_SIG_MSG (0xC0000000) holds signals that are in no frame.
      if (raw == kIndependentSignals) return {id, true};
      fail(at, "message id " + std::to_string(raw) + " is out of range");
    }
    return {id, extended};
  }
  void skip_to_semicolon() {
    while (tok_.kind != Tok::end && !at_punct(';')) advance();
    if (tok_.kind == Tok::end) unexpected("';'");
    advance();
  }
  // Consumes the rest of the current line's tokens (for BS_ and the like).
  void skip_line(std::uint32_t line) {
    while (tok_.kind != Tok::end && tok_.line == line) advance();
  }

  Message* message_by_id(const Token& at, std::uint32_t id, bool extended) {
    for (Message& m : db_.messages) {
      if (m.id == id && m.extended == extended) return &m;
    }
    (void)at;
    return nullptr;
  }
  Signal* signal_of(Message* m, std::string_view name) {
    if (!m) return nullptr;
    for (Signal& s : m->signals) {
      if (s.name == name) return &s;
    }
    return nullptr;
  }

  void statement() {
    if (tok_.kind != Tok::ident) unexpected("a DBC keyword");
    const Token kw = tok_;
    const std::string_view k = kw.text;
    advance();
    if (k == "VERSION") {
      db_.version = string_literal("the version string");
    } else if (k == "NS_") {
      expect_punct(':');
      // The new-symbols list: indented keyword names on the following lines.
      while (tok_.kind == Tok::ident && tok_.line > kw.line && tok_.column > 1 &&
             is_section_keyword(tok_.text)) {
        advance();
      }
    } else if (k == "BS_") {
      expect_punct(':');
      skip_line(prev_.line);
    } else if (k == "BU_") {
      expect_punct(':');
      // The node list ends with its line.
      while (tok_.kind == Tok::ident && tok_.line == kw.line && !is_section_keyword(tok_.text)) {
        db_.nodes.push_back(ident("a node"));
      }
    } else if (k == "BO_") {
      message();
    } else if (k == "SG_") {
      fail(kw, "SG_ outside a message (no BO_ before it)");
    } else if (k == "CM_") {
      comment();
    } else if (k == "VAL_") {
      value_descriptions();
    } else if (k == "VAL_TABLE_") {
      const std::string name = ident("a value table name");
      db_.value_tables[name] = value_list();
    } else if (k == "BA_DEF_" || k == "BA_DEF_REL_") {
      attribute_definition(k == "BA_DEF_REL_");
    } else if (k == "BA_DEF_DEF_" || k == "BA_DEF_DEF_REL_") {
      attribute_default();
    } else if (k == "BA_") {
      attribute_value();
    } else if (k == "SIG_VALTYPE_") {
      signal_value_type();
    } else if (is_section_keyword(k)) {
      skip_to_semicolon();  // BO_TX_BU_, SG_MUL_VAL_, EV_, SIG_GROUP_, BA_REL_, ...
    } else {
      fail(kw, "unknown keyword '" + std::string(k) + "'");
    }
  }

  void message() {
    const Token id_at = tok_;
    const auto [id, extended] = message_id();
    Message m;
    m.id = id;
    m.extended = extended;
    m.name = ident("a message name");
    expect_punct(':');
    m.size = static_cast<std::uint32_t>(unsigned_integer("the message size", 64));
    if (tok_.kind == Tok::ident && !is_section_keyword(tok_.text)) m.transmitter = ident("a node");
    std::vector<Token> signal_at;
    while (at_ident("SG_")) {
      advance();
      signal_at.push_back(tok_);
      m.signals.push_back(signal());
      if (m.signals.back().mux == MuxRole::multiplexor) {
        if (m.multiplexor >= 0) fail(prev_, "message '" + m.name + "' has two multiplexor signals");
        m.multiplexor = static_cast<int>(m.signals.size() - 1);
      }
    }
    for (std::size_t k = 0; k < m.signals.size(); ++k) {
      const Signal& s = m.signals[k];
      if (s.mux == MuxRole::multiplexed && m.multiplexor < 0) {
        fail(signal_at[k], "signal '" + s.name + "' of message '" + m.name +
                        "' is multiplexed but the message has no multiplexor (M)");
      }
    }
    if (message_by_id(id_at, m.id, m.extended)) {
      fail(id_at, "message id " + std::to_string(m.id) + " is defined twice");
    }
    db_.messages.push_back(std::move(m));
  }

  Signal signal() {
    Signal s;
    const Token name_at = tok_;
    s.name = ident("a signal name");
    if (tok_.kind == Tok::ident) {
      // Multiplexing: M, m<n> or m<n>M.
      const std::string_view t = tok_.text;
      if (t == "M") {
        s.mux = MuxRole::multiplexor;
      } else if (t.size() >= 2 && t[0] == 'm' && digit(t[1])) {
        std::size_t end = 1;
        while (end < t.size() && digit(t[end])) ++end;
        if (end != t.size() && !(end + 1 == t.size() && t[end] == 'M')) {
          fail(tok_, "bad multiplexer indicator '" + std::string(t) + "'");
        }
        s.mux = MuxRole::multiplexed;
        std::from_chars(t.data() + 1, t.data() + end, s.mux_value);
      } else {
        unexpected("':' or a multiplexer indicator (M, m<n>)");
      }
      advance();
    }
    expect_punct(':');
    const Token start_at = tok_;
    s.start_bit = static_cast<std::uint16_t>(unsigned_integer("the start bit", 511));
    expect_punct('|');
    const Token length_at = tok_;
    s.length = static_cast<std::uint16_t>(unsigned_integer("the signal length", 64));
    if (s.length == 0) fail(length_at, "signal length must be 1 to 64 bits");
    expect_punct('@');
    if (tok_.kind != Tok::number || (tok_.text != "0" && tok_.text != "1")) {
      // "@1+" may lex as the number "1" then "+", or as "1" followed by "-".
      unexpected("the byte order 0 (Motorola) or 1 (Intel)");
    }
    s.byte_order = tok_.text == "1" ? ByteOrder::intel : ByteOrder::motorola;
    advance();
    if (at_punct('+')) {
      s.value_type = ValueType::unsigned_integer;
    } else if (at_punct('-')) {
      s.value_type = ValueType::signed_integer;
    } else {
      unexpected("'+' (unsigned) or '-' (signed)");
    }
    advance();
    expect_punct('(');
    s.factor = number("the factor");
    expect_punct(',');
    s.offset = number("the offset");
    expect_punct(')');
    expect_punct('[');
    s.minimum = number("the minimum");
    expect_punct('|');
    s.maximum = number("the maximum");
    expect_punct(']');
    s.unit = string_literal("the unit string");
    const std::uint32_t line = prev_.line;
    while (tok_.kind != Tok::end && tok_.line == line && !at_ident("SG_")) {
      if (at_punct(',')) {
        advance();
        continue;
      }
      s.receivers.push_back(ident("a receiver node"));
    }
    s.factor_divisor = exact_divisor(s.factor);
    if (!signal_layout(s, s.required_bytes)) {
      fail(start_at, "signal '" + s.name + "' does not fit in 64 bytes");
    }
    (void)name_at;
    return s;
  }

  std::vector<ValueDescription> value_list() {
    std::vector<ValueDescription> v;
    while (!at_punct(';')) {
      if (tok_.kind == Tok::end) unexpected("';'");
      const std::int64_t value = signed_integer("a value");
      v.push_back({value, string_literal("a value description string")});
    }
    advance();
    std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.value < b.value; });
    return v;
  }

  void comment() {
    if (tok_.kind == Tok::string) {
      db_.comment = string_literal("a comment");
    } else if (at_ident("BU_")) {
      advance();
      const std::string node = ident("a node name");
      db_.node_comments[node] = string_literal("a comment");
    } else if (at_ident("BO_") || at_ident("SG_")) {
      const bool sig = at_ident("SG_");
      advance();
      const Token at = tok_;
      const auto [id, extended] = message_id();
      std::string name = sig ? ident("a signal name") : "";
      std::string text = string_literal("a comment");
      Message* m = message_by_id(at, id, extended);
      if (!m) {
        warn(at, "comment for unknown message id " + std::to_string(id) + " ignored");
      } else if (!sig) {
        m->comment = std::move(text);
      } else if (Signal* s = signal_of(m, name)) {
        s->comment = std::move(text);
      } else {
        warn(at, "comment for unknown signal '" + name + "' of message '" + m->name + "' ignored");
      }
    } else if (at_ident("EV_")) {
      skip_to_semicolon();
      return;
    } else {
      unexpected("a comment string or BU_, BO_, SG_, EV_");
    }
    expect_punct(';');
  }

  void value_descriptions() {
    if (tok_.kind != Tok::number) {  // VAL_ of an environment variable
      skip_to_semicolon();
      return;
    }
    const Token at = tok_;
    const auto [id, extended] = message_id();
    const std::string name = ident("a signal name");
    std::vector<ValueDescription> values = value_list();
    Message* m = message_by_id(at, id, extended);
    Signal* s = signal_of(m, name);
    if (!m) {
      warn(at, "value descriptions for unknown message id " + std::to_string(id) + " ignored");
    } else if (!s) {
      warn(at, "value descriptions for unknown signal '" + name + "' of message '" + m->name +
                   "' ignored");
    } else {
      s->values = std::move(values);
    }
  }

  // BA_DEF_ [BU_|BO_|SG_|EV_] "name" TYPE ... ;  kept as text.
  void attribute_definition(bool relation) {
    AttributeDefinition d;
    if (tok_.kind == Tok::ident) d.object = ident("an object type");
    d.name = string_literal("the attribute name");
    std::string type;
    while (!at_punct(';')) {
      if (tok_.kind == Tok::end) unexpected("';'");
      if (!type.empty() && !(tok_.kind == Tok::punct && tok_.text == ",")) type += ' ';
      type += tok_.kind == Tok::string ? "\"" + std::string(tok_.text) + "\"" : std::string(tok_.text);
      advance();
    }
    advance();
    d.type = std::move(type);
    if (relation) d.object = "REL:" + d.object;
    db_.attribute_definitions.push_back(std::move(d));
  }

  std::string attribute_literal() {
    if (tok_.kind == Tok::string) return string_literal("a value");
    if (tok_.kind == Tok::number || tok_.kind == Tok::ident) {
      std::string v(tok_.text);
      advance();
      return v;
    }
    unexpected("an attribute value");
  }

  void attribute_default() {
    const std::string name = string_literal("the attribute name");
    const std::string value = attribute_literal();
    expect_punct(';');
    for (AttributeDefinition& d : db_.attribute_definitions) {
      if (d.name == name) d.default_value = value;
    }
  }

  void attribute_value() {
    const std::string name = string_literal("the attribute name");
    if (at_ident("BO_") || at_ident("SG_")) {
      const bool sig = at_ident("SG_");
      advance();
      const Token at = tok_;
      const auto [id, extended] = message_id();
      const std::string signal = sig ? ident("a signal name") : "";
      const std::string value = attribute_literal();
      expect_punct(';');
      Message* m = message_by_id(at, id, extended);
      if (!m) return;  // attributes of unknown messages carry no meaning for decoding
      if (!sig) {
        m->attributes[name] = value;
      } else if (Signal* s = signal_of(m, signal)) {
        s->attributes[name] = value;
      }
      return;
    }
    if (at_ident("BU_") || at_ident("EV_")) {
      skip_to_semicolon();
      return;
    }
    db_.attributes[name] = attribute_literal();
    expect_punct(';');
  }

  void signal_value_type() {
    const Token at = tok_;
    const auto [id, extended] = message_id();
    const std::string name = ident("a signal name");
    if (at_punct(':')) advance();
    const Token type_at = tok_;
    const std::uint64_t type = unsigned_integer("the value type (0, 1 or 2)", 3);
    expect_punct(';');
    Signal* s = signal_of(message_by_id(at, id, extended), name);
    if (!s) fail(at, "SIG_VALTYPE_ for unknown signal '" + name + "'");
    if (type == 1) {
      if (s->length != 32) fail(type_at, "float signal '" + name + "' must be 32 bits long");
      s->value_type = ValueType::float32;
    } else if (type == 2) {
      if (s->length != 64) fail(type_at, "double signal '" + name + "' must be 64 bits long");
      s->value_type = ValueType::float64;
    } else if (type == 3) {
      fail(type_at, "SIG_VALTYPE_ 3 is not defined (0 integer, 1 float, 2 double)");
    }
  }

  void finish() {}

  Lexer lex_;
  Token tok_;
  Token prev_;
  Database db_;
};

}  // namespace

const std::string* Signal::label_for(std::int64_t raw) const {
  auto it = std::lower_bound(values.begin(), values.end(), raw,
                             [](const ValueDescription& v, std::int64_t r) { return v.value < r; });
  return it != values.end() && it->value == raw ? &it->label : nullptr;
}

const Signal* Message::find_signal(std::string_view signal_name) const {
  for (const Signal& s : signals) {
    if (s.name == signal_name) return &s;
  }
  return nullptr;
}

const Message* Database::find_message(std::uint32_t id, bool extended) const {
  for (const Message& m : messages) {
    if (m.id == id && m.extended == extended) return &m;
  }
  return nullptr;
}

const Message* Database::find_message(std::string_view message_name) const {
  for (const Message& m : messages) {
    if (m.name == message_name) return &m;
  }
  return nullptr;
}

Database parse_dbc(std::string_view text, const std::string& source_name) {
  return Parser(text, source_name).parse();
}

Database load_dbc_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DbcError(path + ": cannot open DBC file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_dbc(text.str(), path);
}

std::string_view default_dbc_text() { return embedded::default_dbc; }

const Database& default_dbc() {
  static const Database db = parse_dbc(default_dbc_text(), "<embedded mill-turn.dbc>");
  return db;
}

}  // namespace toolpose::can
