#include "mtconnect_command.hpp"

#include <chrono>
#include <ostream>

#include "options.hpp"
#include "toolpose/can/time_format.hpp"
#include "toolpose/machine/axis_decoder.hpp"
#include "toolpose/machine/mtconnect.hpp"
#include "toolpose/machine/pose_pipeline.hpp"

namespace toolpose::tools {

void add_mtconnect_options(CLI::App& cmd, MtconnectOptions& o) {
  cmd.add_option("--machine", o.machine_path, "Machine file (default: embedded mill-turn-xyc)");
  cmd.add_option("--uuid", o.uuid, "The Device's uuid (default: toolpose-<machine name>)");
  add_frame_options(cmd, o.reference, o.tool);
}

Exit run_mtconnect_devices(const MtconnectOptions& o, const Io& io) {
  machine::MachineSetup setup = machine::load_setup(o.machine_path);
  setup.machine = with_frames(setup.machine, o.reference, o.tool);
  print_warnings(setup.warnings, io.err);
  const auto layout = machine::drive_layout_of(setup);
  const std::string uuid = o.uuid.empty() ? "toolpose-" + setup.machine->name : o.uuid;
  const auto now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                       std::chrono::system_clock::now().time_since_epoch())
                       .count();
  io.out << machine::mtconnect_devices_xml(*setup.machine, layout.get(), uuid, can::iso_time(now));
  return Exit::success;
}

}  // namespace toolpose::tools
