// `toolpose sim` (docs/interface.md, "sim"): the frames of sim_frames.cpp to a log file or live to
// a SocketCAN interface, paced by their own times.
#include "sim_command.hpp"

#include <array>
#include <chrono>
#include <fstream>
#include <ostream>
#include <thread>

#include "toolpose/can/candump.hpp"
#include "toolpose/can/socketcan.hpp"
#include "toolpose/machine/machine_file.hpp"

namespace toolpose::tools {

Exit run_sim(const SimOptions& o, const Io& io) {
  if (o.out_path.empty() == o.can_interface.empty()) {
    throw UsageError("give either --out FILE or --can IFACE");
  }
  const machine::MachineSetup setup = machine::load_setup(o.machine_path);
  print_warnings(setup.warnings, io.err);
  if (!o.out_path.empty()) {
    std::ofstream file;
    std::ostream* out = &io.out;
    if (o.out_path != "-") {
      file.open(o.out_path, std::ios::binary | std::ios::trunc);
      if (!file) throw machine::InputFileError(o.out_path + ": cannot write");
      out = &file;
    }
    std::string buf;
    std::array<char, can::kMaxLogLineLength> line;
    const auto warnings = generate_sim_frames(o, setup, [&](const can::CanFrame& f) {
      buf.append(line.data(), can::format_log_line(f, line));
      if (buf.size() > (1u << 20)) {
        out->write(buf.data(), static_cast<std::streamsize>(buf.size()));
        buf.clear();
      }
    });
    out->write(buf.data(), static_cast<std::streamsize>(buf.size()));
    out->flush();
    if (!*out) throw machine::InputFileError(o.out_path + ": write error");
    print_warnings(warnings, io.err);
    return Exit::success;
  }
  // Live: frames at real time, paced by their own timestamps.
  can::SocketCanWriter writer(o.can_interface);
  std::int64_t first = -1;
  const auto t0 = std::chrono::steady_clock::now();
  const auto warnings = generate_sim_frames(o, setup, [&](const can::CanFrame& f) {
    if (first < 0) first = f.timestamp_ns;
    std::this_thread::sleep_until(t0 + std::chrono::nanoseconds(f.timestamp_ns - first));
    writer.send(f);
  });
  print_warnings(warnings, io.err);
  return Exit::success;
}

}  // namespace toolpose::tools
