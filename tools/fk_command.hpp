#pragma once
/// `toolpose fk [--machine FILE] [--euler ORDER] [--reference FRAME] [--tool FRAME]
/// [--rate NAME=RATE]... [--jacobian] NAME=VALUE...` — one pose object on stdout.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <CLI/App.hpp>

#include "command.hpp"

namespace toolpose::tools {

struct FkOptions {
  std::string machine_path;
  std::string euler_order = "ZYX";
  std::vector<std::string> assignments;  ///< NAME=VALUE
  std::string reference;                 ///< empty: the machine's reference_frame
  std::string tool;                      ///< empty: the machine's tool_frame
  std::string channel;             ///< empty: the first (docs/interface.md, "Channels and buses")
  std::vector<std::string> rates;  ///< NAME=RATE (mm/s, deg/s); others 0
  bool jacobian = false;
  std::optional<std::int32_t> tool_number;  ///< --tool-number (machines with tools; default 0)
};

/// Registers the subcommand's options on `cmd`, bound to `options`.
void add_fk_options(CLI::App& cmd, FkOptions& options);

/// Runs it. Throws UsageError or machine::InputFileError; writes the pose to io.out.
Exit run_fk(const FkOptions& options, const Io& io);

}  // namespace toolpose::tools
