#pragma once
/// The channels of machine files (docs/interface.md, "Channels and buses"): `channels`, each with
/// its tool frame, its fixed reference or a reference picked by a signal, and its tools; or, in a
/// file without them, the one channel `main`. Shared by machine files and URDF machines; not a
/// public header.

#include <filesystem>

#include <nlohmann/json.hpp>

#include "toolpose/machine/json_reader.hpp"
#include "toolpose/machine/machine.hpp"

namespace toolpose::machine::detail {

/// Reads `channels` of `doc` (if any) into m.channels, once m.joints are read and before the tree
/// is built: names, frames by name, each channel's tools (their tip frames join the tree);
/// m.tools becomes the first channel's. Refuses `reference_frame`, `tool_frame` and `tools` at
/// the top level beside `channels`. A file without `channels` is left as it is.
void read_channels(const JsonReader& r, const nlohmann::ordered_json& doc, Machine& m,
                   const std::filesystem::path& base_dir);

/// Once the tree is built and the values known: each channel's frames resolved and its joints
/// found (channel_values); the machine's frame pair is the first channel's. A file without
/// `channels` gets the channel `main` of the machine's own frames and tools, with every value.
void resolve_channels(const JsonReader& r, Machine& m);

}  // namespace toolpose::machine::detail
