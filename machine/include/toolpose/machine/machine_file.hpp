#pragma once
/// Reading and writing machine files and the embedded default machine (docs/interface.md,
/// "Machine file").

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "toolpose/can/dbc.hpp"
#include "toolpose/machine/json_reader.hpp"
#include "toolpose/machine/machine.hpp"

namespace toolpose::machine {

/// A machine file that cannot be used. what() is the one-line message for the user:
/// `FILE: JSON.PATH: reason` (or `FILE:LINE:COLUMN: reason` for JSON syntax errors).
using MachineFileError = InputFileError;

/// Parses and validates machine-file text. `source_name` names it in messages; `base_dir` is
/// where `can.dbc` is resolved. Throws MachineFileError.
Machine parse_machine(std::string_view text, const std::string& source_name,
                      const std::filesystem::path& base_dir);

/// Reads and parses a machine file, or a URDF robot description (`.urdf`: docs/interface.md,
/// "URDF"; the reference frame is the root link, the tool frame the one leaf link — with several
/// leaves tool_index is −1 until with_frames names one — and the axes are on the default
/// layout). Throws MachineFileError (also when it cannot be read).
Machine load_machine_file(const std::filesystem::path& path);

/// The name a movable value's message and signal take in the default layout: the value's name
/// with every character outside [A-Za-z0-9_] as '_' (`J.x` → `J_x`).
std::string default_layout_name(std::string_view value_name);

/// The default CAN layout extended to a machine's movable values (docs/interface.md, "Every
/// machine runs on CAN"): the k-th value in file order is id 0x181 + k, message `<NAME>_AXIS`
/// (8 bytes), signal `<NAME>_ActualPosition`, int32 little-endian at bits 0–31, factor 0.0001, in
/// the value's unit. Throws InputFileError when the ids would pass 0x7FF.
can::Database default_layout_dbc(const Machine& machine);

/// The embedded default machine `mill-turn-xyc` (docs/interface.md, "Machine file").
const Machine& default_machine();

/// The text of the embedded default machine file.
std::string_view default_machine_text();

/// A tool as the machine file's inline table and /api/v1/tools write it: `{"number", "pocket",
/// "offset", "rpy" (when not zero), "diameter", "comment"}`.
nlohmann::ordered_json tool_to_json(const Tool& tool);

/// Where the active tool comes from, as /api/v1/tools and `decode --check` say it:
/// `{"source": "signal", "signal": NAME}`, `{"source": "canopen", "node", "object"}` or
/// `{"source": "option"}` (--tool-number, HTTP).
nlohmann::ordered_json active_tool_json(const ActiveToolSource& active);

/// The machine file's `tools`, the table inline.
nlohmann::ordered_json tools_to_json(const Tools& tools);

/// The machine file's `channels` (docs/interface.md, "Channels and buses"), tools inline.
nlohmann::ordered_json channels_to_json(const Machine& m);

/// The machine in the machine-file format (the joints as described, the CAN part as given).
nlohmann::ordered_json machine_to_json(const Machine& m);

}  // namespace toolpose::machine
