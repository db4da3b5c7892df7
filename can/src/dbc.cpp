#include "toolpose/can/dbc.hpp"

#include "dbc_lexer.hpp"
#include "read_file.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace toolpose::embedded {
extern const std::string_view default_dbc;
}

namespace toolpose::can {

const std::string* Signal::label_for(std::int64_t raw) const {
  auto it = std::lower_bound(values.begin(), values.end(), raw,
                             [](const ValueDescription& v, std::int64_t r) { return v.value < r; });
  return it != values.end() && it->value == raw ? &it->label : nullptr;
}

const Signal* Message::find_signal(std::string_view signal_name) const {
  for (const Signal& s : signals) {
    if (s.name == signal_name) return &s;
  }
  for (const Signal& s : signals) {
    if (!s.short_name.empty() && s.short_name == signal_name) return &s;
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
  for (const Message& m : messages) {
    if (!m.short_name.empty() && m.short_name == message_name) return &m;
  }
  return nullptr;
}

namespace {

// The length of the valid UTF-8 sequence at s[i], 0 when there is none.
std::size_t utf8_sequence(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned c = b(i);
  std::size_t n;
  unsigned min;
  if (c < 0x80) return 1;
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2, min = 0x80;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3, min = 0x800;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4, min = 0x10000;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  unsigned cp = c & (0x7F >> n);
  for (std::size_t k = 1; k < n; ++k) {
    if ((b(i + k) & 0xC0) != 0x80) return 0;
    cp = cp << 6 | (b(i + k) & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

// Windows-1252's 0x80–0x9F; the five bytes it leaves undefined keep their C1 code points.
constexpr char16_t kCp1252High[32] = {
    0x20AC, 0x0081, 0x201A, 0x0192, 0x201E, 0x2026, 0x2020, 0x2021, 0x02C6, 0x2030, 0x0160,
    0x2039, 0x0152, 0x008D, 0x017D, 0x008F, 0x0090, 0x2018, 0x2019, 0x201C, 0x201D, 0x2022,
    0x2013, 0x2014, 0x02DC, 0x2122, 0x0161, 0x203A, 0x0153, 0x009D, 0x017E, 0x0178};

void append_utf8(std::string& out, unsigned cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | cp >> 6);
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xE0 | cp >> 12);
    out += static_cast<char>(0x80 | (cp >> 6 & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

}  // namespace

std::string dbc_text_as_utf8(std::string_view text, bool& converted) {
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);  // a UTF-8 byte-order mark
  converted = false;
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = utf8_sequence(text, i);
    if (n == 0) {
      converted = true;
      break;
    }
    i += n;
  }
  if (!converted) return std::string(text);
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (char ch : text) {
    const unsigned c = static_cast<unsigned char>(ch);
    append_utf8(out, c >= 0x80 && c < 0xA0 ? kCp1252High[c - 0x80] : c);
  }
  return out;
}

std::size_t first_invalid_utf8(std::string_view text) {
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = text[i] == '\0' ? 0 : utf8_sequence(text, i);
    if (n == 0) return i;
    i += n;
  }
  return std::string_view::npos;
}

Database parse_dbc(std::string_view text, const std::string& source_name) {
  // Most DBC files are plain ASCII or UTF-8 and are parsed where they lie; others are converted.
  bool ascii = true;
  for (char c : text) ascii = ascii && static_cast<unsigned char>(c) < 0x80;
  if (ascii) return dbc_detail::parse_utf8(text, source_name);
  bool converted = false;
  const std::string utf8 = dbc_text_as_utf8(text, converted);
  Database db = dbc_detail::parse_utf8(utf8, source_name);
  if (converted) {
    db.warnings.insert(db.warnings.begin(), "1:1: the text is not UTF-8: read as Windows-1252");
  }
  return db;
}

Database load_dbc_file(const std::string& path) {
  std::string text;
  if (!detail::read_whole_file(path, text)) {
    throw DbcError(path + ": cannot open DBC file: " + std::strerror(errno));
  }
  return parse_dbc(text, path);
}

std::string_view default_dbc_text() {
  return embedded::default_dbc;
}

const Database& default_dbc() {
  static const Database db = parse_dbc(default_dbc_text(), "<embedded mill-turn.dbc>");
  return db;
}

}  // namespace toolpose::can
