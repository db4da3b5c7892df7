#pragma once
/// The CAN part of machine files (docs/interface.md, "Machine file", "CANopen drives"): `can`
/// (a DBC, a SYNC COB-ID or a CANopen bus with its nodes) and `axes`, or the default layout when
/// the file has neither. Shared by machine files and URDF machines; not a public header.

#include <filesystem>

#include <nlohmann/json.hpp>

#include "toolpose/machine/json_reader.hpp"
#include "toolpose/machine/machine.hpp"

namespace toolpose::machine::detail {

/// Reads `can` and `axes` of `doc` into `m` (whose values are known); `base_dir` resolves the
/// DBC and EDS paths. Fails through `r` naming the JSON path.
void read_can(const JsonReader& r, const nlohmann::ordered_json& doc, Machine& m,
              const std::filesystem::path& base_dir);

}  // namespace toolpose::machine::detail
