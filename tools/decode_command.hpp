#pragma once
/// `toolpose decode FILE [--dbc DBC] [--all]` — one JSON object per decoded frame.
/// `toolpose decode --check [--dbc DBC | --machine FILE]` — what the DBC holds and its warnings.

#include <optional>
#include <string>

#include <CLI/App.hpp>

#include "command.hpp"
#include "toolpose/can/dbc.hpp"
#include "toolpose/can/frame.hpp"

namespace toolpose::tools {

struct DecodeOptions {
  std::string file;
  std::string dbc_path;
  std::string machine_path;
  std::string eds_path;          ///< one drive's EDS/DCF instead of a DBC or machine
  std::optional<unsigned> node;  ///< that drive's node id (default: a DCF's own, else 1)
  bool all = false;
  bool check = false;
};

void add_decode_options(CLI::App& cmd, DecodeOptions& options);

/// Appends the JSON object of one frame (`message` may be null for unknown ids).
void append_decoded_frame(std::string& out, const can::CanFrame& frame,
                          const can::Message* message);

Exit run_decode(const DecodeOptions& options, const Io& io);

}  // namespace toolpose::tools
