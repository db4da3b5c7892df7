#pragma once
/// `toolpose replay FILE [--machine FILE] [--format jsonl|csv|summary] [--strict]
///  [--pose-on cycle|frame] [--cycle-timeout MS]` — poses from a candump log.

#include <string>

#include <CLI/App.hpp>

#include "command.hpp"

namespace toolpose::tools {

struct ReplayOptions {
  std::string file;
  std::string machine_path;
  std::string format = "jsonl";
  bool strict = false;
  std::string pose_on;  ///< empty: the machine's default
  double cycle_timeout_ms = 20;
  std::string euler_order = "ZYX";
  bool progress = true;  ///< a progress bar on stderr when it is a terminal and the file is large
};

void add_replay_options(CLI::App& cmd, ReplayOptions& options);

Exit run_replay(const ReplayOptions& options, const Io& io);

}  // namespace toolpose::tools
