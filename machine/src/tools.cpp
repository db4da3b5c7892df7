#include "toolpose/machine/tools.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/euler.hpp"
#include "toolpose/machine/json_reader.hpp"

namespace toolpose::machine {

const Tool* ToolTable::find(std::int32_t number) const {
  auto it = std::lower_bound(tools.begin(), tools.end(), number,
                             [](const Tool& t, std::int32_t n) { return t.number < n; });
  return it != tools.end() && it->number == number ? &*it : nullptr;
}

void ToolTable::put(Tool tool) {
  auto it = std::lower_bound(tools.begin(), tools.end(), tool.number,
                             [](const Tool& t, std::int32_t n) { return t.number < n; });
  if (it != tools.end() && it->number == tool.number) {
    *it = std::move(tool);
  } else {
    tools.insert(it, std::move(tool));
  }
}

bool ToolTable::erase(std::int32_t number) {
  auto it = std::lower_bound(tools.begin(), tools.end(), number,
                             [](const Tool& t, std::int32_t n) { return t.number < n; });
  if (it == tools.end() || it->number != number) return false;
  tools.erase(it);
  return true;
}

void update_transform(Tool& tool) {
  namespace kin = toolpose::kinematics;
  tool.rotates = !tool.rpy_deg.isZero();
  tool.T_mount_tip.R = tool.rotates ? kin::rpy_to_matrix(kin::deg_to_rad(tool.rpy_deg.x()),
                                                         kin::deg_to_rad(tool.rpy_deg.y()),
                                                         kin::deg_to_rad(tool.rpy_deg.z()))
                                    : Eigen::Matrix3d::Identity();
  tool.T_mount_tip.p = tool.offset_mm;
}

namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

// A decimal number as LinuxCNC writes and reads them: optional sign, digits with an optional
// point (`.005`, `5.`), an optional exponent. Nothing else: no inf, nan or hex.
std::optional<double> parse_decimal(std::string_view s) {
  std::size_t i = 0;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
  std::size_t digits = 0;
  while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i, ++digits;
  if (i < s.size() && s[i] == '.') {
    ++i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i, ++digits;
  }
  if (digits == 0) return std::nullopt;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    std::size_t exponent = 0;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i, ++exponent;
    if (exponent == 0) return std::nullopt;
  }
  if (i != s.size()) return std::nullopt;
  // from_chars takes no leading '+'.
  std::string_view body = s.substr(s[0] == '+' ? 1 : 0);
  double v = 0;
  const auto [end, ec] = std::from_chars(body.data(), body.data() + body.size(), v);
  if (ec != std::errc() || end != body.data() + body.size() || !std::isfinite(v))
    return std::nullopt;
  return v;
}

}  // namespace

namespace {

// Where in the tool table a word is, for its error: FILE:LINE:COLUMN: reason.
struct TableLine {
  const std::string& file;
  std::size_t line;
  [[noreturn]] void fail(std::size_t column, const std::string& reason) const {
    throw InputFileError(file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " +
                         reason);
  }
};

// One word of a tool line, a letter and its number at `column`, into `tool` (`seen` the letters
// so far; `t_column` where T is, for a tool listed twice).
void read_tool_word(const TableLine& at, std::string_view word, std::size_t column, Tool& tool,
                    bool (&seen)[26], std::size_t& t_column) {
  const char letter =
      static_cast<char>(word[0] >= 'a' && word[0] <= 'z' ? word[0] - 'a' + 'A' : word[0]);
  if (letter < 'A' || letter > 'Z' ||
      std::string_view("TPXYZABCUVWDIJQ").find(letter) == std::string_view::npos) {
    at.fail(column, "unknown word '" + std::string(word) +
                        "' (expected T, P, X, Y, Z, A, B, C, U, V, W, D, I, J or Q)");
  }
  if (seen[letter - 'A'])
    at.fail(column, std::string("word ") + letter + " given twice on one line");
  seen[letter - 'A'] = true;
  const std::string_view number = word.substr(1);
  const auto value = parse_decimal(number);
  if (!value) {
    at.fail(column + 1, "malformed number '" + std::string(number) + "' after " + letter +
                            " (expected a decimal number such as +120.5)");
  }
  auto integral = [&](const char* what) {
    if (*value != std::floor(*value) || std::abs(*value) > 2147483647.0) {
      at.fail(column + 1,
              std::string(what) + " must be a whole number, got '" + std::string(number) + "'");
    }
    return static_cast<std::int32_t>(*value);
  };
  switch (letter) {
    case 'T':
      tool.number = integral("the tool number T");
      if (tool.number <= 0) {
        at.fail(column + 1, "the tool number T must be positive, got '" + std::string(number) +
                                "' (tool 0 is \"no tool\" and is not listed)");
      }
      t_column = column;
      break;
    case 'P':
      tool.pocket = integral("the pocket P");
      if (tool.pocket < 0) {
        at.fail(column + 1, "the pocket P must not be negative, got '" + std::string(number) + "'");
      }
      break;
    case 'X':
      tool.offset_mm.x() = *value;
      break;
    case 'Y':
      tool.offset_mm.y() = *value;
      break;
    case 'Z':
      tool.offset_mm.z() = *value;
      break;
    case 'D':
      tool.diameter_mm = *value;
      break;
    default:
      tool.other_words.emplace_back(word);
      break;
  }
}

// The words of one line's `body` (the part before `;`) into a tool; `t_column` where T is.
Tool read_tool_line(const TableLine& at, std::string_view body, std::size_t& t_column) {
  Tool tool;
  bool seen[26] = {};
  std::size_t i = 0;
  while (i < body.size()) {
    if (is_space(body[i])) {
      ++i;
      continue;
    }
    const std::size_t start = i;
    while (i < body.size() && !is_space(body[i])) ++i;
    read_tool_word(at, body.substr(start, i - start), start + 1, tool, seen, t_column);
  }
  const std::size_t first_word = body.find_first_not_of(" \t\r\v\f") + 1;
  if (!seen['T' - 'A']) at.fail(first_word, "missing tool number T");
  if (!seen['P' - 'A']) at.fail(first_word, "missing pocket P");
  return tool;
}

}  // namespace

ToolTable parse_tool_table(std::string_view text, const std::string& file) {
  ToolTable table;
  std::vector<std::size_t> line_of;  // per tool in table.tools, the line it came from
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t eol = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (eol == text.size() && line.empty()) break;
    std::string_view body = line;
    std::string_view comment;
    if (const std::size_t semi = line.find(';'); semi != std::string_view::npos) {
      body = line.substr(0, semi);
      comment = trim(line.substr(semi + 1));
    }
    if (trim(body).empty()) continue;  // blank, or a comment line
    const TableLine at{file, line_no};
    std::size_t t_column = 0;
    Tool tool = read_tool_line(at, body, t_column);
    tool.comment = std::string(comment);
    if (const Tool* before = table.find(tool.number)) {
      const std::size_t k = static_cast<std::size_t>(before - table.tools.data());
      at.fail(t_column, "tool " + std::to_string(tool.number) + " listed twice (first on line " +
                            std::to_string(line_of[k]) + ")");
    }
    auto it = std::lower_bound(table.tools.begin(), table.tools.end(), tool.number,
                               [](const Tool& t, std::int32_t n) { return t.number < n; });
    line_of.insert(line_of.begin() + (it - table.tools.begin()), line_no);
    update_transform(tool);
    table.tools.insert(it, std::move(tool));
  }
  return table;
}

namespace {
void append_fixed(std::string& out, char letter, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, " %c%+f", letter, v + 0.0);
  out += buf;
}
}  // namespace

std::string tool_table_text(const ToolTable& table) {
  std::string out;
  for (const Tool& t : table.tools) {
    out += "T" + std::to_string(t.number) + " P" + std::to_string(t.pocket);
    append_fixed(out, 'X', t.offset_mm.x());
    append_fixed(out, 'Y', t.offset_mm.y());
    append_fixed(out, 'Z', t.offset_mm.z());
    if (t.diameter_mm) append_fixed(out, 'D', *t.diameter_mm);
    for (const std::string& w : t.other_words) out += " " + w;
    if (!t.comment.empty()) out += " ;" + t.comment;
    out += '\n';
  }
  return out;
}

}  // namespace toolpose::machine
