// The `toolpose` executable as users run it: exit codes, stdout/stderr, --help.
#include <gtest/gtest.h>

#include "support/run_command.hpp"

namespace toolpose::tools {
namespace {

const std::string kExe = TOOLPOSE_EXE;
const std::string kSource = TOOLPOSE_SOURCE_DIR;

TEST(Cli, FkPrintsOnePoseAndExitsZero) {
  const auto r = test::run_command(kExe + " fk X=40 Y=5 C=90");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find(R"("position":[5.0,-40.0,0.0])"), std::string::npos) << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(Cli, UsageErrorsExitTwo) {
  auto r = test::run_command(kExe + " fk X=40 Y=5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("missing joint 'C'"), std::string::npos) << r.err;
  r = test::run_command(kExe + " fk X=40 Y=5 C=90 W=1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown joint 'W'"), std::string::npos) << r.err;
  r = test::run_command(kExe + " fk --no-such-flag X=1");
  EXPECT_EQ(r.exit_code, 2);
  r = test::run_command(kExe);
  EXPECT_EQ(r.exit_code, 2);
  r = test::run_command(kExe + " dh");
  EXPECT_EQ(r.exit_code, 2);
}

TEST(Cli, BadFilesExitOne) {
  auto r = test::run_command(kExe + " fk --machine /nonexistent.json X=1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "toolpose: /nonexistent.json: cannot open machine file: no such file\n");
  r = test::run_command("echo '{\"axes\": 5}' | " + kExe + " dh -");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "toolpose: <stdin>: axes: expected a non-empty array of axis lines\n");
}

TEST(Cli, EveryCommandHasHelp) {
  for (const char* cmd : {"", " fk", " dh", " replay", " decode", " sim"}) {
    const auto r = test::run_command(kExe + cmd + " --help");
    EXPECT_EQ(r.exit_code, 0) << cmd;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << cmd << r.out;
  }
}

TEST(Cli, DhReadsAFile) {
  const auto r = test::run_command(
      "echo '{\"axes\": [{\"point\": [0,0,0], \"direction\": [0,0,1]}, "
      "{\"point\": [100,0,0], \"direction\": [0,0,1]}]}' | " +
      kExe + " dh -");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(R"("a":100.0)"), std::string::npos) << r.out;
}

TEST(Cli, ExampleMachinesRun) {
  const auto r =
      test::run_command(kExe + " fk --machine " + kSource +
                        "/examples/machines/mill-turn-xyzbc.json X=10 Y=0 Z=0 B=30 C=45");
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST(Cli, SimThenReplayAccountsForEveryLine) {
  const std::string log = ::testing::TempDir() + "cli-flat.log";
  auto r = test::run_command(kExe + " sim flat --duration 1 --rate 100 --out " + log);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_command(kExe + " replay " + log + " --format summary");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(R"("lines":303,"frames":303,"skipped_lines":0,"malformed_lines":0,)"
                       R"("decoded_frames":303,"unmapped_frames":0,"decode_errors":0,"poses":101)"),
            std::string::npos)
      << r.out;
  // The programmed end point of the default flat: (20, 15, 0) in the spindle frame.
  EXPECT_NE(r.out.find(R"("C":{"value":-36.8699)"), std::string::npos) << r.out;
  // stdin works too, and canplayer-style files pass through unchanged.
  r = test::run_command("cat " + log + " | " + kExe + " replay - --format csv | wc -l");
  EXPECT_EQ(r.out, "102\n");
}

TEST(Cli, CanCommandsReportBadInput) {
  auto r = test::run_command(kExe + " replay /nonexistent.log");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "toolpose: /nonexistent.log: cannot open: No such file or directory\n");
  r = test::run_command(kExe + " sim flat");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("give either --out FILE or --can IFACE"), std::string::npos) << r.err;
  r = test::run_command(kExe + " sim wobble --out /dev/null");
  EXPECT_EQ(r.exit_code, 2);
  r = test::run_command(kExe + " replay /dev/null --format xml");
  EXPECT_EQ(r.exit_code, 2);
  r = test::run_command(kExe + " decode /dev/null --dbc /nonexistent.dbc");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "toolpose: /nonexistent.dbc: cannot open DBC file: No such file or directory\n");
  r = test::run_command(kExe + " sim flat --can nosuchcan0 --duration 0.01");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nosuchcan0: "), std::string::npos) << r.err;
}

}  // namespace
}  // namespace toolpose::tools

namespace toolpose::tools {
namespace {

TEST(Cli, VersionNamesTheProjectVersion) {
  const auto r = test::run_command(kExe + " --version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out.rfind(std::string("toolpose ") + TOOLPOSE_VERSION, 0), 0u) << r.out;
}

TEST(Cli, AnUnknownCommandIsNamedWithTheList) {
  auto r = test::run_command(kExe + " bogus");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(r.err.substr(0, r.err.find('\n')),
            "toolpose: unknown command 'bogus' (commands: fk, dh, replay, decode, sim, "
            "mtconnect-devices)");
  r = test::run_command(kExe + " replya x.log");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err.substr(0, r.err.find('\n')),
            "toolpose: unknown command 'replya' (did you mean 'replay'?) (commands: fk, dh, "
            "replay, decode, sim, mtconnect-devices)");
}

}  // namespace
}  // namespace toolpose::tools
