// `toolpose sim`'s options (docs/interface.md, "`toolpose` command line and `toolposed`") and
// the check that the program parameters given are the program's own.
#include <algorithm>
#include <string>
#include <string_view>
#include <vector>

#include "sim_command.hpp"

namespace toolpose::tools {

void add_sim_options(CLI::App& cmd, SimOptions& o) {
  cmd.add_option("PROGRAM", o.program,
                 "flat, circle, radial-drill, y-drill or turn (X/Y/C mill-turn machines), or sweep "
                 "(any machine: every movable joint between its limits)")
      ->required()
      ->check(CLI::IsMember(
          {"flat", "circle", "radial-drill", "y-drill", "turn", "sweep", "five-axis"}));
  cmd.add_option("--machine", o.machine_path, "Machine file (default: embedded mill-turn-xyc)");
  cmd.add_option("--rate", o.rate_hz, "Updates per axis per second")->capture_default_str();
  cmd.add_option("--duration", o.duration_s, "Length of the program in seconds")
      ->capture_default_str();
  cmd.add_option("--start", o.start_s, "Time of the first frame (s since the Unix epoch)")
      ->capture_default_str();
  cmd.add_option("--interface", o.interface, "Interface name written in the log")
      ->capture_default_str();
  auto* out = cmd.add_option("--out", o.out_path, "Write a candump log here (- for stdout)");
  auto* live = cmd.add_option("--can", o.can_interface, "Send live to this SocketCAN interface");
  out->excludes(live);
  live->excludes(out);
  ProgramParams& p = o.params;
  cmd.add_option("--distance", p.distance_mm,
                 "flat: distance of the flat from the spindle axis (mm)")
      ->capture_default_str();
  cmd.add_option("--length", p.length_mm, "flat: length of the flat (mm)")->capture_default_str();
  cmd.add_option("--radius", p.radius_mm, "circle: radius (mm)")->capture_default_str();
  cmd.add_option("--center-x", p.center_x_mm, "circle: centre x in the spindle frame (mm)")
      ->capture_default_str();
  cmd.add_option("--center-y", p.center_y_mm, "circle: centre y in the spindle frame (mm)")
      ->capture_default_str();
  cmd.add_option("--holes", p.holes, "radial-drill, y-drill: number of holes around the part")
      ->capture_default_str();
  cmd.add_option("--start-x", p.start_x_mm, "drills: X above each hole (mm)")
      ->capture_default_str();
  cmd.add_option("--depth-x", p.depth_x_mm, "drills: X at the bottom of each hole (mm)")
      ->capture_default_str();
  cmd.add_option("--offset-y", p.offset_y_mm, "y-drill: Y offset of the holes (mm)")
      ->capture_default_str();
  cmd.add_option("--rpm", p.rpm, "turn, five-axis: spindle speed (1/min)")->capture_default_str();
  cmd.add_option("--x", p.turn_x_mm, "turn: X at the start (mm)")->capture_default_str();
  cmd.add_option("--feed", p.feed_mm_per_rev, "turn: X change per revolution (mm)")
      ->capture_default_str();
  cmd.add_option("--helix-radius", p.helix_radius_mm,
                 "five-axis: radius of the helix the tool tip draws on the part (mm)")
      ->capture_default_str();
  cmd.add_option("--helix-z-start", p.helix_z_start_mm,
                 "five-axis: tool tip along the spindle axis at the start (mm)")
      ->capture_default_str();
  cmd.add_option("--helix-z-end", p.helix_z_end_mm, "five-axis: and at the end (mm)")
      ->capture_default_str();
  cmd.add_option("--tilt", p.tilt_deg, "five-axis: B swings between −tilt and +tilt (deg)")
      ->capture_default_str();
  // Which program parameters were given, to refuse those the program does not take.
  for (const char* name :
       {"--distance", "--length", "--radius", "--center-x", "--center-y", "--holes", "--start-x",
        "--depth-x", "--offset-y", "--rpm", "--x", "--feed", "--helix-radius", "--helix-z-start",
        "--helix-z-end", "--tilt"}) {
    cmd.get_option(name)->each([&o, name](const std::string&) { o.given_params.push_back(name); });
  }
  cmd.add_option("--fault", o.faults,
                 "CANopen machines, AXIS@SECONDS: that axis's drive sends an EMCY (0x7305) and "
                 "goes to fault at that time (repeatable)");
  cmd.add_option("--tools", o.tools,
                 "Machines whose tool comes from a DBC signal: the tools put in the spindle, "
                 "N[@SECONDS],N@SECONDS,... (the first at 0 unless given; default: the table's "
                 "first tool); the tip stays on the program's path across each change")
      ->type_name("LIST");
  cmd.add_option("--silence", o.silences,
                 "CANopen machines, AXIS@SECONDS: that axis's drive stops sending (heartbeat and "
                 "PDOs) at that time (repeatable)");
}

namespace {

// The parameters each program takes (their options), as the help lists them.
std::vector<std::string_view> program_params(SimProgram p) {
  switch (p) {
    case SimProgram::flat:
      return {"--distance", "--length"};
    case SimProgram::circle:
      return {"--radius", "--center-x", "--center-y"};
    case SimProgram::radial_drill:
      return {"--holes", "--start-x", "--depth-x"};
    case SimProgram::y_drill:
      return {"--holes", "--start-x", "--depth-x", "--offset-y"};
    case SimProgram::turn:
      return {"--rpm", "--x", "--feed"};
    case SimProgram::five_axis:
      return {"--rpm", "--helix-radius", "--helix-z-start", "--helix-z-end", "--tilt"};
    case SimProgram::sweep:
      break;
  }
  return {};
}

}  // namespace

void check_sim_params(SimProgram program, const SimOptions& o) {
  const std::vector<std::string_view> takes = program_params(program);
  for (const std::string& given : o.given_params) {
    if (std::find(takes.begin(), takes.end(), given) != takes.end()) continue;
    std::string list;
    for (std::string_view t : takes) list += (list.empty() ? "" : ", ") + std::string(t);
    throw UsageError(given + ": not a parameter of " + o.program + " (" + o.program + " takes " +
                     (list.empty() ? std::string("none") : list) + ")");
  }
}

}  // namespace toolpose::tools
