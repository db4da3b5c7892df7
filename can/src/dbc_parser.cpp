// The DBC parser: text in, Database out (the grammar and what is read: dbc.hpp). The lookups,
// the text encoding (parse_dbc) and file loading are in dbc.cpp.
#include "toolpose/can/dbc.hpp"
#include "toolpose/can/decode.hpp"

#include "dbc_lexer.hpp"
#include "dbc_message.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <tuple>
#include <utility>

namespace toolpose::can {
namespace {

using namespace dbc_detail;

constexpr std::uint32_t kExtendedFlag = 0x80000000u;
constexpr std::uint64_t kIndependentSignals = 0xC0000000u;

class Parser {
  struct ExtendedMux {  // one SG_MUL_VAL_, resolved once the whole file is read
    Token at;
    std::uint32_t id = 0;
    bool extended = false;
    std::string signal;
    std::string selector;
    std::vector<MuxRange> ranges;
  };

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
      // Vector's VECTOR__INDEPENDENT_SIG_MSG (0xC0000000; some tools drop bit 31) holds signals
      // that are in no frame: id 0x40000000 is above every CAN id, so no frame matches it.
      if (raw == kIndependentSignals || raw == (kIndependentSignals & ~kExtendedFlag)) {
        return {static_cast<std::uint32_t>(kIndependentSignals & ~kExtendedFlag), true};
      }
      fail(at, "message id " + std::to_string(raw) + " is out of range");
    }
    return {id, extended};
  }
  void skip_to_semicolon() {
    while (tok_.kind != Tok::end && !at_punct(';')) advance();
    end_statement();
  }
  // The ';' that ends a statement; a file that ends where only it is missing still loads.
  void end_statement() {
    if (tok_.kind == Tok::end) {
      warn(prev_, "the file ends without the last ';'");
      return;
    }
    expect_punct(';');
  }
  // Consumes the rest of the current line's tokens (for BS_ and the like).
  void skip_line(std::uint32_t line) {
    while (tok_.kind != Tok::end && tok_.line == line) advance();
  }

  Message* message_by_id(std::uint32_t id, bool extended) {
    for (Message& m : db_.messages) {
      if (m.id == id && m.extended == extended) return &m;
    }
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
      // The node list ends with its line, or goes on over indented lines (some tools wrap it).
      while (tok_.kind == Tok::ident && !is_section_keyword(tok_.text) &&
             (tok_.line == prev_.line || tok_.column > 1)) {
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
    } else if (k == "SG_MUL_VAL_") {
      extended_multiplexing();
    } else if (is_section_keyword(k)) {
      skip_to_semicolon();  // BO_TX_BU_, EV_, SIG_GROUP_, BA_REL_, ...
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
    std::vector<bool> bare;  // a bare `m`
    while (at_ident("SG_")) {
      advance();
      signal_at.push_back(tok_);
      m.signals.push_back(signal());
      bare.push_back(bare_m_);
      if (m.signals.back().mux == MuxRole::multiplexor && !bare_m_ && m.multiplexor < 0) {
        m.multiplexor = static_cast<int>(m.signals.size() - 1);
      }
    }
    for (std::size_t k = 0; k < m.signals.size(); ++k) {
      if (!bare[k]) continue;
      if (m.multiplexor >= 0) {
        fail(signal_at[k], "signal '" + m.signals[k].name + "' of message '" + m.name +
                               "' has a bare 'm' but the message has a multiplexor (M) already");
      }
      m.multiplexor = static_cast<int>(k);  // a bare m: the multiplexor of a message without M
    }
    if (message_by_id(m.id, m.extended)) {
      fail(id_at, "message id " + std::to_string(m.id) + " is defined twice");
    }
    db_.messages.push_back(std::move(m));
    signal_at_.push_back(std::move(signal_at));
  }

  Signal signal() {
    Signal s;
    bare_m_ = false;
    s.name = ident("a signal name");
    if (tok_.kind == Tok::ident) {
      // Multiplexing: M, m<n>, m<n>M, or a bare m.
      const std::string_view t = tok_.text;
      if (t == "M" || t == "m") {
        s.mux = MuxRole::multiplexor;
        s.selects = true;
        bare_m_ = t == "m";
      } else if (t.size() >= 2 && t[0] == 'm' && digit(t[1])) {
        std::size_t end = 1;
        while (end < t.size() && digit(t[end])) ++end;
        if (end != t.size() && !(end + 1 == t.size() && t[end] == 'M')) {
          fail(tok_, "bad multiplexer indicator '" + std::string(t) + "'");
        }
        s.mux = MuxRole::multiplexed;
        s.selects = end != t.size();  // m<n>M: selected, and a multiplexor itself
        if (std::from_chars(t.data() + 1, t.data() + end, s.mux_value).ec != std::errc()) {
          fail(tok_, "multiplexer value in '" + std::string(t) + "' is out of range");
        }
      } else {
        unexpected("':' or a multiplexer indicator (M, m<n>, m<n>M)");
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
    return s;
  }

  std::vector<ValueDescription> value_list() {
    std::vector<ValueDescription> v;
    while (!at_punct(';') && tok_.kind != Tok::end) {
      const std::int64_t value = signed_integer("a value");
      v.push_back({value, string_literal("a value description string")});
    }
    end_statement();
    std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.value < b.value; });
    return v;
  }

  // `BO_ ID` or `SG_ ID NAME` after CM_ or BA_ "name".
  struct ObjectRef {
    Token at;
    bool signal = false;
    std::uint32_t id = 0;
    bool extended = false;
    std::string name;
  };
  ObjectRef object_ref() {
    ObjectRef r;
    r.signal = at_ident("SG_");
    advance();
    r.at = tok_;
    std::tie(r.id, r.extended) = message_id();
    if (r.signal) r.name = ident("a signal name");
    return r;
  }
  // The message (and signal) a reference names; a warning, naming `what`, when the file never
  // defines it.
  std::pair<Message*, Signal*> resolve(const ObjectRef& r, const std::string& what) {
    Message* m = message_by_id(r.id, r.extended);
    if (!m) {
      warn(r.at, what + " for unknown message id " + std::to_string(r.id) + " ignored");
      return {nullptr, nullptr};
    }
    if (!r.signal) return {m, nullptr};
    Signal* s = signal_of(m, r.name);
    if (!s)
      warn(r.at,
           what + " for unknown signal '" + r.name + "' of message '" + m->name + "' ignored");
    return {m, s};
  }

  void comment() {
    if (tok_.kind == Tok::string) {
      db_.comment = string_literal("a comment");
    } else if (at_ident("BU_")) {
      advance();
      const std::string node = ident("a node name");
      db_.node_comments[node] = string_literal("a comment");
    } else if (at_ident("BO_") || at_ident("SG_")) {
      const ObjectRef ref = object_ref();
      std::string text = string_literal("a comment");
      if (auto [m, s] = resolve(ref, "comment"); s) {
        s->comment = std::move(text);
      } else if (m && !ref.signal) {
        m->comment = std::move(text);
      }
    } else if (at_ident("EV_")) {
      skip_to_semicolon();
      return;
    } else {
      unexpected("a comment string or BU_, BO_, SG_, EV_");
    }
    end_statement();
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
    Message* m = message_by_id(id, extended);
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
    while (!at_punct(';') && tok_.kind != Tok::end) {
      if (!type.empty() && !(tok_.kind == Tok::punct && tok_.text == ",")) type += ' ';
      type +=
          tok_.kind == Tok::string ? "\"" + std::string(tok_.text) + "\"" : std::string(tok_.text);
      advance();
    }
    end_statement();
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
    end_statement();
    for (AttributeDefinition& d : db_.attribute_definitions) {
      if (d.name == name) d.default_value = value;
    }
  }

  void attribute_value() {
    const std::string name = string_literal("the attribute name");
    if (at_ident("BO_") || at_ident("SG_")) {
      const ObjectRef ref = object_ref();
      const std::string value = attribute_literal();
      end_statement();
      if (auto [m, s] = resolve(ref, "attribute '" + name + "'"); s) {
        s->attributes[name] = value;
      } else if (m && !ref.signal) {
        m->attributes[name] = value;
      }
      return;
    }
    if (at_ident("BU_") || at_ident("EV_")) {
      skip_to_semicolon();
      return;
    }
    db_.attributes[name] = attribute_literal();
    end_statement();
  }

  void signal_value_type() {
    const Token at = tok_;
    const auto [id, extended] = message_id();
    const std::string name = ident("a signal name");
    if (at_punct(':')) advance();
    const Token type_at = tok_;
    const std::uint64_t type = unsigned_integer("the value type (0, 1 or 2)", 3);
    end_statement();
    Signal* s = signal_of(message_by_id(id, extended), name);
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

  // SG_MUL_VAL_ MESSAGE_ID SIGNAL MULTIPLEXOR LOW-HIGH[, LOW-HIGH]... ;
  void extended_multiplexing() {
    ExtendedMux e;
    e.at = tok_;
    std::tie(e.id, e.extended) = message_id();
    e.signal = ident("a signal name");
    e.selector = ident("the multiplexor signal's name");
    while (!at_punct(';') && tok_.kind != Tok::end) {
      if (at_punct(',')) {
        advance();
        continue;
      }
      const Token range_at = tok_;
      MuxRange r{};
      r.low = signed_integer("a range like 2-5");
      // `2-5` lexes as the numbers 2 and -5; `2 - 5` as 2, '-', 5.
      if (tok_.kind == Tok::number && tok_.text.front() == '-') {
        r.high = -signed_integer("the end of the range");
      } else {
        expect_punct('-');
        r.high = signed_integer("the end of the range");
      }
      if (r.high < r.low) fail(range_at, "multiplexor range ends before it starts");
      e.ranges.push_back(r);
    }
    end_statement();
    if (e.ranges.empty()) fail(e.at, "SG_MUL_VAL_ for '" + e.signal + "' gives no value range");
    extended_mux_.push_back(std::move(e));
  }

  // What the whole file says about each message: multiplexing, long names, layout checks.
  void finish() {
    for (const ExtendedMux& e : extended_mux_) resolve_extended(e);
    for (std::size_t mi = 0; mi < db_.messages.size(); ++mi) {
      // Findings about signal k are placed where the file defines it.
      struct AtSignals : MessageIssues {
        Parser& p;
        const std::vector<Token>& at;
        AtSignals(Parser& parser, const std::vector<Token>& tokens) : p(parser), at(tokens) {}
        void warn(std::size_t k, const std::string& why) override { p.warn(at[k], why); }
        [[noreturn]] void fail(std::size_t k, const std::string& why) override {
          p.fail(at[k], why);
        }
      } issues(*this, signal_at_[mi]);
      resolve_message(db_.messages[mi], issues);
    }
  }

  void resolve_extended(const ExtendedMux& e) {
    Message* m = message_by_id(e.id, e.extended);
    if (!m) {
      warn(e.at, "SG_MUL_VAL_ for unknown message id " + std::to_string(e.id) + " ignored");
      return;
    }
    Signal* s = signal_of(m, e.signal);
    Signal* sel = signal_of(m, e.selector);
    if (!s || !sel) {
      warn(e.at, "SG_MUL_VAL_ for unknown signal '" + (s ? e.selector : e.signal) +
                     "' of message '" + m->name + "' ignored");
      return;
    }
    if (s == sel) fail(e.at, "SG_MUL_VAL_: signal '" + e.signal + "' cannot select itself");
    if (!s->selected_on.empty())
      fail(e.at, "SG_MUL_VAL_ for signal '" + e.signal + "' given twice");
    s->mux = MuxRole::multiplexed;
    s->selector = static_cast<int>(sel - m->signals.data());
    s->selected_on = e.ranges;
    sel->selects = true;
    if (sel->mux == MuxRole::none) sel->mux = MuxRole::multiplexor;
  }

  Lexer lex_;
  Token tok_;
  Token prev_;
  Database db_;
  bool bare_m_ = false;                        // the signal just read had a bare `m`
  std::vector<std::vector<Token>> signal_at_;  // where each message's signals are, for messages
  std::vector<ExtendedMux> extended_mux_;
};

}  // namespace

Database dbc_detail::parse_utf8(std::string_view text, const std::string& source_name) {
  return Parser(text, source_name).parse();
}

}  // namespace toolpose::can
