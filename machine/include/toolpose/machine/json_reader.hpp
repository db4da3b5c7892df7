#pragma once
/// Reading JSON input files (machine files, DH axis files) with messages that point at the place:
/// `FILE: JSON.PATH: reason`, or `FILE:LINE:COLUMN: invalid JSON: reason` for syntax errors.

#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace toolpose::machine {

/// An input file that cannot be used; what() is the one-line message for the user.
class InputFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parses JSON text; syntax errors become InputFileError with line and column.
nlohmann::ordered_json parse_json_text(std::string_view text, const std::string& source_name);

/// Reads a whole file as text; failures become InputFileError naming the file.
std::string read_text_file(const std::string& path, std::string_view what);

/// Typed access to a parsed document. Every accessor takes the JSON path of the value it reads
/// and fails with `source: path: reason`.
class JsonReader {
 public:
  explicit JsonReader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& reason) const;

  /// `path.key`, or `key` at the top level.
  static std::string member(const std::string& path, std::string_view key);

  void expect_object(const nlohmann::ordered_json& j, const std::string& path) const;
  /// Refuses keys other than `allowed`: a misspelt key is an error, not silently ignored.
  void only_keys(const nlohmann::ordered_json& j, const std::string& path,
                 std::initializer_list<std::string_view> allowed) const;
  const nlohmann::ordered_json& required(const nlohmann::ordered_json& obj, const std::string& path,
                                         std::string_view key) const;
  /// A non-empty string.
  std::string string(const nlohmann::ordered_json& j, const std::string& path) const;
  /// A finite number.
  double number(const nlohmann::ordered_json& j, const std::string& path) const;
  double number_or(const nlohmann::ordered_json& obj, const std::string& path, std::string_view key,
                   double fallback) const;
  /// An array of three finite numbers.
  Eigen::Vector3d vec3(const nlohmann::ordered_json& j, const std::string& path) const;

 private:
  std::string source_;  // a copy: a temporary name must not dangle
};

}  // namespace toolpose::machine
