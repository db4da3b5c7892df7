#pragma once
/// `toolpose mtconnect-devices [--machine FILE] [--uuid UUID]` — the MTConnectDevices document an
/// agent loads as its Devices.xml for toolposed's SHDR adapter (docs/interface.md, "MTConnect").

#include <string>

#include <CLI/App.hpp>

#include "command.hpp"

namespace toolpose::tools {

struct MtconnectOptions {
  std::string machine_path;
  std::string uuid;       ///< empty: toolpose-<machine name>
  std::string reference;  ///< the frame pair the Path's tool position is of (empty: the machine's)
  std::string tool;
};

void add_mtconnect_options(CLI::App& cmd, MtconnectOptions& options);
Exit run_mtconnect_devices(const MtconnectOptions& options, const Io& io);

}  // namespace toolpose::tools
