#pragma once
/// `toolpose sim PROGRAM [options] (--out FILE | --can IFACE)` — CAN traffic of a machining
/// program on the machine's layout: a candump log, or live at real time. On a CANopen machine
/// the traffic of its bus: SYNC, the synchronous TPDOs, heartbeats (docs/interface.md, "What the
/// interfaces show").

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <CLI/App.hpp>

#include "command.hpp"
#include "sim_programs.hpp"
#include "toolpose/can/frame.hpp"
#include "toolpose/machine/axis_decoder.hpp"

namespace toolpose::tools {

struct SimOptions {
  std::string program;
  std::string machine_path;
  double rate_hz = 1000;
  double duration_s = 2;
  double start_s = 1765000000;  ///< time of the first frame, seconds since the Unix epoch
  std::string interface = "can0";
  std::string out_path;
  std::string can_interface;
  ProgramParams params;
  /// CANopen machines: "AXIS@SECONDS" — that axis's drive sends EMCY 0x7305 and goes to fault
  /// (its position stays where it was).
  std::vector<std::string> faults;
  /// CANopen machines: "AXIS@SECONDS" — that axis's drive falls silent (no heartbeat, no PDOs),
  /// as a node that lost power or went bus-off.
  std::vector<std::string> silences;
  /// The program parameters given on the command line (`--radius`, ...), in order: a parameter
  /// the program does not take is a usage error.
  std::vector<std::string> given_params;
  /// Machines whose tool comes from a DBC signal (docs/interface.md, "Tools"): the tools put in,
  /// `N[@SECONDS],N@SECONDS,...` (the first at 0 unless given). Empty: the table's first tool
  /// for the whole program.
  std::string tools;
};

void add_sim_options(CLI::App& cmd, SimOptions& options);

/// Throws UsageError for a program parameter given (`--radius`, ...) that `program` does not
/// take, naming those it does (sim_options.cpp).
void check_sim_params(SimProgram program, const SimOptions& options);

/// Generates the program's frames in time order (pure: no clock, no IO). Throws UsageError for
/// options that make no program (a parameter of another program, a fault or silence after the
/// end), machine::InputFileError for a machine sim cannot drive. Returns warnings for the user:
/// one per joint the program drives outside its limits, with the count of cycles.
std::vector<std::string> generate_sim_frames(
    const SimOptions& options, const machine::MachineSetup& setup,
    const std::function<void(const can::CanFrame&)>& on_frame);

Exit run_sim(const SimOptions& options, const Io& io);

}  // namespace toolpose::tools
