#pragma once
/// `toolpose fk [--machine FILE] [--euler ORDER] NAME=VALUE...` — one pose object on stdout.

#include <string>
#include <vector>

#include <CLI/App.hpp>

#include "command.hpp"

namespace toolpose::tools {

struct FkOptions {
  std::string machine_path;
  std::string euler_order = "ZYX";
  std::vector<std::string> assignments;  ///< NAME=VALUE
};

/// Registers the subcommand's options on `cmd`, bound to `options`.
void add_fk_options(CLI::App& cmd, FkOptions& options);

/// Runs it. Throws UsageError or machine::InputFileError; writes the pose to io.out.
Exit run_fk(const FkOptions& options, const Io& io);

}  // namespace toolpose::tools
