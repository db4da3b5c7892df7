#pragma once
/// The tools of machine files (docs/interface.md, "Tools"): `tools` with its inline or LinuxCNC
/// table and where the active tool comes from. Shared by machine files and URDF machines; not a
/// public header.

#include <filesystem>

#include <nlohmann/json.hpp>

#include "toolpose/machine/json_reader.hpp"
#include "toolpose/machine/machine.hpp"

namespace toolpose::machine::detail {

/// Reads a `tools` object at JSON path `at` ("tools", "channels[1].tools"): the frames it names
/// checked against the joints', the table read (`base_dir` resolves its file), the active tool's
/// source (node and object only when `canopen`).
Tools read_tools(const JsonReader& r, const std::string& at, const nlohmann::ordered_json& spec,
                 const std::vector<JointDescription>& joints, const std::filesystem::path& base_dir,
                 bool canopen);

/// Reads `tools` of `doc` (if any) into m.tools, once m.joints are read: the frames it names are
/// checked against the joints' (the tip frame joins the tree when it is built); `base_dir`
/// resolves the table file. A CANopen machine is known by `can.canopen`. Fails through `r`
/// naming the JSON path; a table file's own errors are `FILE:LINE:COLUMN: reason`.
void read_machine_tools(const JsonReader& r, const nlohmann::ordered_json& doc, Machine& m,
                        const std::filesystem::path& base_dir);

}  // namespace toolpose::machine::detail
