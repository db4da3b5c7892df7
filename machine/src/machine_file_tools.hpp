#pragma once
/// The tools of machine files (docs/interface.md, "Tools"): `tools` with its inline or LinuxCNC
/// table and where the active tool comes from. Shared by machine files and URDF machines; not a
/// public header.

#include <filesystem>

#include <nlohmann/json.hpp>

#include "toolpose/machine/json_reader.hpp"
#include "toolpose/machine/machine.hpp"

namespace toolpose::machine::detail {

/// Reads `tools` of `doc` (if any) into m.tools, once m.joints are read: the frames it names are
/// checked against the joints' (the tip frame joins the tree when it is built); `base_dir`
/// resolves the table file. A CANopen machine is known by `can.canopen`. Fails through `r`
/// naming the JSON path; a table file's own errors are `FILE:LINE:COLUMN: reason`.
void read_machine_tools(const JsonReader& r, const nlohmann::ordered_json& doc, Machine& m,
                        const std::filesystem::path& base_dir);

}  // namespace toolpose::machine::detail
