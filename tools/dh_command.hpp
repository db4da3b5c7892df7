#pragma once
/// `toolpose dh AXES.json` — classic DH parameters and frames from joint axis lines.

#include <string>
#include <string_view>

#include <CLI/App.hpp>
#include <nlohmann/json.hpp>

#include "command.hpp"

namespace toolpose::tools {

struct DhOptions {
  std::string axes_path;  ///< `-` for stdin
};

void add_dh_options(CLI::App& cmd, DhOptions& options);

/// The output document for axes-file text (pure: the tests feed it directly).
/// Throws machine::InputFileError naming `source_name` and the JSON path.
nlohmann::ordered_json dh_from_axes_text(std::string_view text, const std::string& source_name);

Exit run_dh(const DhOptions& options, const Io& io);

}  // namespace toolpose::tools
