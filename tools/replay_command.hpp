#pragma once
/// `toolpose replay FILE [--machine FILE] [--format jsonl|csv|summary] [--strict]
///  [--pose-on cycle|frame|sync] [--cycle-timeout MS] [--reference FRAME] [--tool FRAME]
///  [--velocity] [--channel NAME|all]` — poses from a candump log.

#include <cstdint>
#include <optional>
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
  std::string reference;  ///< empty: the machine's reference_frame
  std::string tool;       ///< empty: the machine's tool_frame
  /// --channel: a channel's name, `all`, or empty (the first channel; docs/interface.md,
  /// "Channels and buses").
  std::string channel;
  bool velocity = false;  ///< csv: append vx,vy,vz,feed
  bool progress = true;   ///< a progress bar on stderr when it is a terminal and the file is large
  std::optional<std::int32_t> tool_number;  ///< machines whose tools name no `active` source
  std::string postgres;   ///< --postgres CONNINFO: every pose into PostgreSQL, as one run
  std::string run_label;  ///< --run-label: the run's label (default: the file's name)
  std::string version;    ///< toolpose's, for the run's row (set by main)
};

void add_replay_options(CLI::App& cmd, ReplayOptions& options);

Exit run_replay(const ReplayOptions& options, const Io& io);

}  // namespace toolpose::tools
