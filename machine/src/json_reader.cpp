#include "toolpose/machine/json_reader.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

namespace toolpose::machine {

using json = nlohmann::ordered_json;

namespace {

// Line and column (1-based) of the first number token equal to `token` outside strings.
std::optional<std::pair<std::size_t, std::size_t>> find_number_token(std::string_view text,
                                                                     std::string_view token) {
  std::size_t line = 1, column = 1;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
        ++column;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (text.compare(i, token.size(), token) == 0 &&
               (i == 0 ||
                std::string_view(" \t\r\n,:[").find(text[i - 1]) != std::string_view::npos)) {
      return std::pair{line, column};
    }
    if (c == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return std::nullopt;
}

}  // namespace

json parse_json_text(std::string_view text, const std::string& source_name) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    // Turn nlohmann's byte offset into line:column, and keep only its reason.
    std::size_t line = 1, column = 1;
    const std::size_t end = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
    for (std::size_t i = 0; i < end; ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    std::string reason = e.what();
    if (auto pos = reason.find(": "); pos != std::string::npos) reason = reason.substr(pos + 2);
    throw InputFileError(source_name + ":" + std::to_string(line) + ":" + std::to_string(column) +
                         ": invalid JSON: " + reason);
  } catch (const json::out_of_range& e) {
    // A number too large for a double (e.g. 1e999): nlohmann names the token but not where it is.
    std::string reason = e.what();
    if (auto pos = reason.find("] "); pos != std::string::npos) reason = reason.substr(pos + 2);
    std::string where;
    if (auto q = reason.find('\''); q != std::string::npos) {
      const std::string token = reason.substr(q + 1, reason.rfind('\'') - q - 1);
      if (auto at = find_number_token(text, token)) {
        where = ":" + std::to_string(at->first) + ":" + std::to_string(at->second);
      }
    }
    throw InputFileError(source_name + where + ": invalid JSON: " + reason +
                         " (not a finite number)");
  }
}

std::string read_text_file(const std::string& path, std::string_view what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::error_code ec;
    const bool exists = std::filesystem::exists(path, ec);
    throw InputFileError(path + ": cannot open " + std::string(what) + ": " +
                         (exists ? "permission denied or not a file" : "no such file"));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputFileError(path + ": read error");
  return text.str();
}

void JsonReader::fail(const std::string& path, const std::string& reason) const {
  throw InputFileError(source_ + ": " + (path.empty() ? "(document)" : path) + ": " + reason);
}

std::string JsonReader::member(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

void JsonReader::expect_object(const json& j, const std::string& path) const {
  if (!j.is_object()) fail(path, "expected an object, got " + std::string(j.type_name()));
}

void JsonReader::only_keys(const json& j, const std::string& path,
                           std::initializer_list<std::string_view> allowed) const {
  for (const auto& [key, value] : j.items()) {
    bool ok = false;
    for (auto a : allowed) ok = ok || key == a;
    if (!ok) {
      std::string list;
      for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      fail(member(path, key), "unknown key (expected one of: " + list + ")");
    }
  }
}

const json& JsonReader::required(const json& obj, const std::string& path,
                                 std::string_view key) const {
  auto it = obj.find(key);
  if (it == obj.end()) fail(member(path, key), "missing (required)");
  return *it;
}

std::string JsonReader::string(const json& j, const std::string& path) const {
  if (!j.is_string()) fail(path, "expected a string, got " + std::string(j.type_name()));
  std::string s = j.get<std::string>();
  if (s.empty()) fail(path, "must not be empty");
  return s;
}

double JsonReader::number(const json& j, const std::string& path) const {
  if (!j.is_number()) fail(path, "expected a number, got " + std::string(j.type_name()));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "number is not finite");
  return v;
}

double JsonReader::number_or(const json& obj, const std::string& path, std::string_view key,
                             double fallback) const {
  auto it = obj.find(key);
  return it == obj.end() ? fallback : number(*it, member(path, key));
}

Eigen::Vector3d JsonReader::vec3(const json& j, const std::string& path) const {
  if (!j.is_array() || j.size() != 3) fail(path, "expected an array of 3 numbers");
  return {number(j[0], path + "[0]"), number(j[1], path + "[1]"), number(j[2], path + "[2]")};
}

}  // namespace toolpose::machine
