// toolpose — command-line tools. main() only wires the subcommands together.
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "decode_command.hpp"
#include "dh_command.hpp"
#include "fk_command.hpp"
#include "mtconnect_command.hpp"
#include "replay_command.hpp"
#include "sim_command.hpp"
#include "toolpose/machine/names.hpp"
#include "toolpose/service/cli.hpp"
#include "toolpose/version.hpp"

namespace {

using namespace toolpose::tools;

// Every subcommand's options, and the subcommand CLI11 says was chosen.
struct Commands {
  FkOptions fk;
  DhOptions dh;
  ReplayOptions replay;
  DecodeOptions decode;
  SimOptions sim;
  MtconnectOptions mtconnect;
  CLI::App* fk_cmd = nullptr;
  CLI::App* dh_cmd = nullptr;
  CLI::App* replay_cmd = nullptr;
  CLI::App* decode_cmd = nullptr;
  CLI::App* sim_cmd = nullptr;
  CLI::App* mtconnect_cmd = nullptr;
};

void add_commands(CLI::App& app, Commands& c, const std::string& version) {
  c.fk_cmd = app.add_subcommand("fk", "Forward kinematics: the pose for given joint values");
  add_fk_options(*c.fk_cmd, c.fk);
  c.dh_cmd = app.add_subcommand("dh", "Classic DH parameters from joint axis lines");
  add_dh_options(*c.dh_cmd, c.dh);
  c.replay_cmd = app.add_subcommand("replay", "Poses from a candump log");
  add_replay_options(*c.replay_cmd, c.replay);
  c.replay.version = version;
  c.decode_cmd = app.add_subcommand("decode", "Decode the signals of a candump log");
  add_decode_options(*c.decode_cmd, c.decode);
  c.sim_cmd = app.add_subcommand("sim", "CAN traffic of a machining program");
  add_sim_options(*c.sim_cmd, c.sim);
  c.mtconnect_cmd = app.add_subcommand(
      "mtconnect-devices", "The MTConnect device document for toolposed's SHDR adapter");
  add_mtconnect_options(*c.mtconnect_cmd, c.mtconnect);
}

// An unknown command is named, with the list and the closest one (CLI11 alone would say only
// that a subcommand is required): false after saying so.
bool known_command(const CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return true;
  std::string names;
  bool known = false;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    names += (names.empty() ? "" : ", ") + sub->get_name();
    known = known || sub->get_name() == argv[1];
  }
  if (!known) {
    std::cerr << "toolpose: unknown command '" << argv[1] << "'"
              << toolpose::machine::closest_word(argv[1], names) << " (commands: " << names
              << ")\nRun with --help for more information.\n";
  }
  return known;
}

// The chosen command; its failures as one line each.
int run_command(const Commands& c) {
  const Io io{std::cout, std::cerr};
  try {
    Exit code = Exit::success;
    if (*c.fk_cmd) code = run_fk(c.fk, io);
    if (*c.dh_cmd) code = run_dh(c.dh, io);
    if (*c.replay_cmd) code = run_replay(c.replay, io);
    if (*c.decode_cmd) code = run_decode(c.decode, io);
    if (*c.sim_cmd) code = run_sim(c.sim, io);
    if (*c.mtconnect_cmd) code = run_mtconnect_devices(c.mtconnect, io);
    std::cout.flush();
    return static_cast<int>(code);
  } catch (const UsageError& e) {
    std::cerr << "toolpose: " << e.what() << "\nRun with --help for more information.\n";
    return static_cast<int>(Exit::usage);
  } catch (const std::exception& e) {
    // Bad input files, DBC errors, I/O and SocketCAN failures: one line naming what and where.
    std::cerr << "toolpose: " << e.what() << '\n';
    return static_cast<int>(Exit::failure);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"toolpose — the tool pose of a mill-turn machine relative to its spindle"};
  app.require_subcommand(1);
  std::string version = std::string("toolpose ") + toolpose::kVersion;
  if (*toolpose::kRevision) version += std::string(" (git ") + toolpose::kRevision + ")";
  app.set_version_flag("--version", version, "Print the version and exit");
  Commands commands;
  add_commands(app, commands, version);
  toolpose::service::cli::one_value_per_occurrence(app);
  if (!known_command(app, argc, argv)) return static_cast<int>(Exit::usage);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return toolpose::service::cli::report_usage_error(app, e, "toolpose", std::cerr);
  }
  return run_command(commands);
}
