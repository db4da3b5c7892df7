#pragma once
// The DBC tokenizer: identifiers, numbers, strings (which may span lines), single punctuation,
// with `//` comments skipped; every token knows its line and column. Private to dbc.cpp.

#include <algorithm>
#include <cstdint>
#include <string>
#include <string_view>

#include "toolpose/can/dbc.hpp"

namespace toolpose::can::dbc_detail {

// The parser proper (dbc_parser.cpp), on text already UTF-8 (parse_dbc in dbc.cpp converts).
Database parse_utf8(std::string_view text, const std::string& source_name);

enum class Tok { ident, number, string, punct, end };

struct Token {
  Tok kind = Tok::end;
  std::string_view text;  // for strings: the raw text between the quotes
  std::uint32_t line = 0;
  std::uint32_t column = 0;
};

inline bool ident_start(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_';
}
inline bool ident_char(char c) {
  return ident_start(c) || (c >= '0' && c <= '9');
}
inline bool digit(char c) {
  return c >= '0' && c <= '9';
}

// The words that start a DBC section: the parser skips unknown sections up to the next one.
inline bool is_section_keyword(std::string_view k) {
  static constexpr std::string_view kKeywords[] = {"VERSION",
                                                   "NS_",
                                                   "BS_",
                                                   "BU_",
                                                   "BO_",
                                                   "SG_",
                                                   "CM_",
                                                   "VAL_",
                                                   "VAL_TABLE_",
                                                   "BA_DEF_",
                                                   "BA_DEF_DEF_",
                                                   "BA_",
                                                   "SIG_VALTYPE_",
                                                   "BO_TX_BU_",
                                                   "SG_MUL_VAL_",
                                                   "EV_",
                                                   "ENVVAR_DATA_",
                                                   "SGTYPE_",
                                                   "SGTYPE_VAL_",
                                                   "BA_DEF_SGTYPE_",
                                                   "BA_SGTYPE_",
                                                   "SIG_TYPE_REF_",
                                                   "SIG_GROUP_",
                                                   "SIGTYPE_VALTYPE_",
                                                   "BA_DEF_REL_",
                                                   "BA_REL_",
                                                   "BA_DEF_DEF_REL_",
                                                   "BU_SG_REL_",
                                                   "BU_EV_REL_",
                                                   "BU_BO_REL_",
                                                   "CAT_DEF_",
                                                   "CAT_",
                                                   "FILTER",
                                                   "NS_DESC_",
                                                   "EV_DATA_"};
  return std::find(std::begin(kKeywords), std::end(kKeywords), k) != std::end(kKeywords);
}

class Lexer {
 public:
  Lexer(std::string_view text, std::string source) : s_(text), source_(std::move(source)) {}

  [[noreturn]] void fail(std::uint32_t line, std::uint32_t column, const std::string& why) const {
    throw DbcError(source_ + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " +
                   why);
  }

  Token next() {
    skip_space_and_comments();
    Token t;
    t.line = line_;
    t.column = column();
    if (i_ >= s_.size()) return t;
    const char c = s_[i_];
    const std::size_t start = i_;
    if (c == '"') {
      ++i_;
      while (i_ < s_.size() && s_[i_] != '"') {
        if (s_[i_] == '\\' && i_ + 1 < s_.size()) ++i_;
        if (s_[i_] == '\n') new_line(i_ + 1);
        ++i_;
      }
      if (i_ >= s_.size()) fail(t.line, t.column, "unterminated string");
      t.kind = Tok::string;
      t.text = s_.substr(start + 1, i_ - start - 1);
      ++i_;
      return t;
    }
    if (ident_start(c)) {
      while (i_ < s_.size() && ident_char(s_[i_])) ++i_;
      t.kind = Tok::ident;
    } else if (digit(c) || ((c == '-' || c == '+' || c == '.') && i_ + 1 < s_.size() &&
                            (digit(s_[i_ + 1]) || s_[i_ + 1] == '.'))) {
      ++i_;
      while (i_ < s_.size() &&
             (digit(s_[i_]) || s_[i_] == '.' || s_[i_] == 'e' || s_[i_] == 'E' ||
              ((s_[i_] == '-' || s_[i_] == '+') && (s_[i_ - 1] == 'e' || s_[i_ - 1] == 'E')))) {
        ++i_;
      }
      t.kind = Tok::number;
    } else {
      ++i_;
      t.kind = Tok::punct;
    }
    t.text = s_.substr(start, i_ - start);
    return t;
  }

 private:
  void new_line(std::size_t at) {
    ++line_;
    line_start_ = at;
  }
  std::uint32_t column() const { return static_cast<std::uint32_t>(i_ - line_start_ + 1); }
  void skip_space_and_comments() {
    while (i_ < s_.size()) {
      const char c = s_[i_];
      if (c == '\n') {
        new_line(++i_);
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
        ++i_;
      } else if (c == '/' && i_ + 1 < s_.size() && s_[i_ + 1] == '/') {
        while (i_ < s_.size() && s_[i_] != '\n') ++i_;  // `//` comment to the end of line
      } else {
        break;
      }
    }
  }

  std::string_view s_;
  std::string source_;  // a copy: a temporary name must not dangle
  std::size_t i_ = 0;
  std::uint32_t line_ = 1;
  std::size_t line_start_ = 0;
};

inline std::string unescape(std::string_view raw) {
  std::string out;
  out.reserve(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (raw[i] == '\\' && i + 1 < raw.size()) ++i;
    out += raw[i];
  }
  return out;
}

}  // namespace toolpose::can::dbc_detail
