// toolpose — command-line tools. main() only wires the subcommands together.
#include <iostream>

#include <CLI/CLI.hpp>

#include "dh_command.hpp"
#include "fk_command.hpp"
#include "toolpose/machine/json_reader.hpp"

int main(int argc, char** argv) {
  using namespace toolpose::tools;
  CLI::App app{"toolpose — the tool pose of a mill-turn machine relative to its spindle"};
  app.require_subcommand(1);

  FkOptions fk;
  CLI::App* fk_cmd = app.add_subcommand("fk", "Forward kinematics: the pose for given joint values");
  add_fk_options(*fk_cmd, fk);

  DhOptions dh;
  CLI::App* dh_cmd = app.add_subcommand("dh", "Classic DH parameters from joint axis lines");
  add_dh_options(*dh_cmd, dh);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message and a hint to --help
    return static_cast<int>(Exit::usage);
  }

  const Io io{std::cout, std::cerr};
  try {
    Exit code = Exit::success;
    if (*fk_cmd) code = run_fk(fk, io);
    if (*dh_cmd) code = run_dh(dh, io);
    std::cout.flush();
    return static_cast<int>(code);
  } catch (const UsageError& e) {
    std::cerr << "toolpose: " << e.what() << "\nRun with --help for more information.\n";
    return static_cast<int>(Exit::usage);
  } catch (const toolpose::machine::InputFileError& e) {
    std::cerr << "toolpose: " << e.what() << '\n';
    return static_cast<int>(Exit::failure);
  } catch (const std::exception& e) {
    std::cerr << "toolpose: " << e.what() << '\n';
    return static_cast<int>(Exit::failure);
  }
}
