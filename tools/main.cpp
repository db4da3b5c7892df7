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

int main(int argc, char** argv) {
  using namespace toolpose::tools;
  CLI::App app{"toolpose — the tool pose of a mill-turn machine relative to its spindle"};
  app.require_subcommand(1);
  std::string version = std::string("toolpose ") + toolpose::kVersion;
  if (*toolpose::kRevision) version += std::string(" (git ") + toolpose::kRevision + ")";
  app.set_version_flag("--version", version, "Print the version and exit");

  FkOptions fk;
  CLI::App* fk_cmd =
      app.add_subcommand("fk", "Forward kinematics: the pose for given joint values");
  add_fk_options(*fk_cmd, fk);

  DhOptions dh;
  CLI::App* dh_cmd = app.add_subcommand("dh", "Classic DH parameters from joint axis lines");
  add_dh_options(*dh_cmd, dh);

  ReplayOptions replay;
  CLI::App* replay_cmd = app.add_subcommand("replay", "Poses from a candump log");
  add_replay_options(*replay_cmd, replay);
  replay.version = version;

  DecodeOptions decode;
  CLI::App* decode_cmd = app.add_subcommand("decode", "Decode the signals of a candump log");
  add_decode_options(*decode_cmd, decode);

  SimOptions sim;
  CLI::App* sim_cmd = app.add_subcommand("sim", "CAN traffic of a machining program");
  add_sim_options(*sim_cmd, sim);
  MtconnectOptions mtconnect;
  CLI::App* mtconnect_cmd = app.add_subcommand(
      "mtconnect-devices", "The MTConnect device document for toolposed's SHDR adapter");
  add_mtconnect_options(*mtconnect_cmd, mtconnect);

  toolpose::service::cli::one_value_per_occurrence(app);

  // An unknown command is named, with the list and the closest one (CLI11 alone would say only
  // that a subcommand is required).
  if (argc > 1 && argv[1][0] != '-') {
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
      return static_cast<int>(Exit::usage);
    }
  }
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

  const Io io{std::cout, std::cerr};
  try {
    Exit code = Exit::success;
    if (*fk_cmd) code = run_fk(fk, io);
    if (*dh_cmd) code = run_dh(dh, io);
    if (*replay_cmd) code = run_replay(replay, io);
    if (*decode_cmd) code = run_decode(decode, io);
    if (*sim_cmd) code = run_sim(sim, io);
    if (*mtconnect_cmd) code = run_mtconnect_devices(mtconnect, io);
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
