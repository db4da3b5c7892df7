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
  for (const char* cmd : {"", " fk", " dh"}) {
    const auto r = test::run_command(kExe + cmd + " --help");
    EXPECT_EQ(r.exit_code, 0) << cmd;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << cmd << r.out;
  }
}

TEST(Cli, DhReadsAFile) {
  const auto r = test::run_command("echo '{\"axes\": [{\"point\": [0,0,0], \"direction\": [0,0,1]}, "
                                   "{\"point\": [100,0,0], \"direction\": [0,0,1]}]}' | " + kExe + " dh -");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(R"("a":100.0)"), std::string::npos) << r.out;
}

TEST(Cli, ExampleMachinesRun) {
  const auto r = test::run_command(kExe + " fk --machine " + kSource +
                                   "/examples/machines/mill-turn-xyzbc.json X=10 Y=0 Z=0 B=30 C=45");
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

}  // namespace
}  // namespace toolpose::tools
