// The `toolpose` executable as users run it: exit codes, stdout/stderr, --help.
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "support/run_command.hpp"

namespace toolpose::tools {
namespace {

const std::string kExe = TOOLPOSE_EXE;
const std::string kSource = TOOLPOSE_SOURCE_DIR;
const std::string kServer = TOOLPOSED_EXE;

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

// --- The first hour (docs/interface.md, "Command-line rules") -----------------------------------

std::string first_line(const std::string& s) {
  return s.substr(0, s.find('\n'));
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(Cli, RepeatableOptionsTakeOneValueBeforeBetweenOrAfterThePositionals) {
  const std::string at_end = " fk X=30 Y=0 C=0 --rate C=3600 --rate X=5";
  const auto reference = test::run_command(kExe + at_end);
  ASSERT_EQ(reference.exit_code, 0) << reference.err;
  ASSERT_NE(reference.out.find("\"velocity\""), std::string::npos);
  for (const char* args :
       {" fk --rate C=3600 --rate X=5 X=30 Y=0 C=0", " fk X=30 --rate C=3600 Y=0 --rate X=5 C=0",
        " fk --rate=C=3600 X=30 Y=0 C=0 --rate X=5"}) {
    const auto r = test::run_command(kExe + args);
    EXPECT_EQ(r.exit_code, 0) << args << ": " << r.err;
    EXPECT_EQ(r.out, reference.out) << args;
  }
  // sim's --fault and --silence around PROGRAM: the same bytes.
  const std::string machine = " --machine " + kSource + "/examples/machines/mill-turn-canopen.json";
  for (const char* option : {"--fault", "--silence"}) {
    std::string logs[3];
    const std::string o = option;
    const std::string lines[3] = {
        " sim " + o + " Y@0.5 " + o + " X@0.7 flat --duration 1" + machine,
        " sim" + machine + " flat " + o + " Y@0.5 --duration 1 " + o + " X@0.7",
        " sim flat" + machine + " --duration 1 " + o + " Y@0.5 " + o + " X@0.7"};
    for (int k = 0; k < 3; ++k) {
      const std::string out = ::testing::TempDir() + "repeat-" + std::to_string(k) + ".log";
      const auto r = test::run_command(kExe + lines[k] + " --out " + out);
      ASSERT_EQ(r.exit_code, 0) << lines[k] << ": " << r.err;
      logs[k] = slurp(out);
    }
    EXPECT_FALSE(logs[0].empty());
    EXPECT_EQ(logs[0], logs[1]) << option;
    EXPECT_EQ(logs[0], logs[2]) << option;
  }
}

TEST(Cli, EveryRateIsFiniteAndItsMessageGivesTheRange) {
  const std::string log = kSource + "/examples/recordings/circle.log";
  for (const char* rate : {"inf", "1e300", "nan", "-1", "1e-9", "5x"}) {
    auto r = test::run_command(kServer + " --replay " + log + " --rate " + rate);
    EXPECT_EQ(r.exit_code, 2) << rate;
    EXPECT_TRUE(r.out.empty()) << rate;
    EXPECT_EQ(first_line(r.err), std::string("toolposed: --rate: '") + rate +
                                     "' is not a rate: give 0 (as fast as possible) or a number "
                                     "from 0.001 to 1000000")
        << r.err;
    r = test::run_command(kServer + " --demo --mqtt mqtt://127.0.0.1 --mqtt-rate-hz " + rate);
    EXPECT_EQ(r.exit_code, 2) << rate;
    EXPECT_EQ(first_line(r.err), std::string("toolposed: --mqtt-rate-hz: '") + rate +
                                     "' is not a rate: give 0 (every pose) or a number from "
                                     "0.001 to 1000000")
        << r.err;
    r = test::run_command(kServer + " --demo --shdr 0 --shdr-rate-hz " + rate);
    EXPECT_EQ(r.exit_code, 2) << rate;
    EXPECT_NE(r.err.find("toolposed: --shdr-rate-hz: '"), std::string::npos) << r.err;
  }
}

TEST(Cli, ParseErrorsNameTheProgramAndTheClosestOption) {
  auto r = test::run_command(kExe + " replay x.log --format xml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(first_line(r.err), "toolpose: --format: xml not in {jsonl,csv,summary}");
  r = test::run_command(kExe + " replay --forma csv x.log");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(first_line(r.err), "toolpose: unknown option '--forma' (did you mean '--format'?)");
  r = test::run_command(kServer + " --lisen 127.0.0.1:0 --demo");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(first_line(r.err), "toolposed: unknown option '--lisen' (did you mean '--listen'?)");
  r = test::run_command(kServer + " --listen 127.0.0.1:99999 --demo");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(first_line(r.err),
            "toolposed: --listen: port 99999 is out of range: give 1-65535, or 0 for a free port");
}

TEST(Cli, AReplayWithoutAPoseNamesTheAxesItNeverHeard) {
  const auto r =
      test::run_command(kExe + " replay " + kSource + "/examples/recordings/circle.log --machine " +
                        kSource + "/examples/machines/arm-6r-dh.json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(r.err, kSource +
                       "/examples/recordings/circle.log: no pose: never heard q4 (id 0x184, "
                       "signal q4_AXIS.q4_ActualPosition), q5 (id 0x185, signal "
                       "q5_AXIS.q5_ActualPosition), q6 (id 0x186, signal "
                       "q6_AXIS.q6_ActualPosition)\n");
}

TEST(Cli, AnEmptyInputIsSaid) {
  const std::string empty = ::testing::TempDir() + "empty.log";
  std::ofstream{empty};
  auto r = test::run_command(kExe + " replay " + empty);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(r.err, empty + ": empty\n");
  r = test::run_command(kExe + " decode " + empty);
  EXPECT_EQ(r.err, empty + ": empty\n");
}

TEST(Cli, TheDemoRefusesAMachineItsRecordingDoesNotCarry) {
  const auto r = test::run_command(kServer + " --demo --listen 127.0.0.1:0 --machine " + kSource +
                                   "/examples/machines/mill-turn-5axis.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(first_line(r.err),
            "toolposed: --demo plays examples/recordings/circle.log, a recording of the default "
            "machine mill-turn-xyc (X, Y, C at 0x181-0x183); for machine 'mill-turn-5axis' it "
            "forms no pose (never heard C (id 0x185, signal C_Actual.C_PositionActual), B (id "
            "0x184, signal B_Actual.B_PositionActual)): give --replay FILE with a recording of "
            "this machine (toolpose sim makes one)");
}

TEST(Cli, SimRefusesParametersThatDoNothingAndWarnsOfLimits) {
  auto r = test::run_command(kExe + " sim flat --radius 5 --out /dev/null");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(first_line(r.err),
            "toolpose: --radius: not a parameter of flat (flat takes --distance, --length)");
  r = test::run_command(kExe + " sim circle --center-x 300 --out /dev/null");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.err,
            "toolpose: warning: circle: 1012 of 2001 cycles put X outside its limits [-10.0, "
            "300.0] mm (the poses are marked invalid)\n");
  r = test::run_command(kExe + " sim flat --machine " + kSource +
                        "/examples/machines/mill-turn-canopen.json --fault Y@9 --duration 2 "
                        "--out /dev/null");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(first_line(r.err),
            "toolpose: --fault: Y@9 is after the end of the program (2 s: give a time up to "
            "--duration)");
  r = test::run_command(kExe + " sim sweep --distance 3 --out /dev/null");
  EXPECT_EQ(first_line(r.err), "toolpose: --distance: not a parameter of sweep (sweep takes none)");
}

TEST(Cli, FilesInTheWrongPlaceAreNamedForWhatTheyAre) {
  auto r =
      test::run_command(kExe + " decode --check --machine " + kSource + "/examples/mill-turn.dbc");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("(this looks like a DBC file: --machine takes a machine file (JSON), "
                       "--dbc takes DBC files)"),
            std::string::npos)
      << r.err;
  // A DBC the machine file names but that is not there: the machine file and the key first.
  const std::string machine = ::testing::TempDir() + "missing-dbc.json";
  std::ofstream(machine) << R"({"format": "toolpose-machine/1", "name": "m",
    "reference_frame": "base", "tool_frame": "tool",
    "joints": [{"name": "X", "type": "prismatic", "parent": "base", "child": "tool"}],
    "can": {"dbc": "bad/sub/none.dbc"}, "axes": {"X": {"signal": "X_Pos"}}})";
  r = test::run_command(kExe + " replay /dev/null --machine " + machine);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "toolpose: " + machine + ": can.dbc: " + ::testing::TempDir() +
                       "bad/sub/none.dbc: cannot open DBC file: No such file or directory\n");
}

TEST(Cli, CanopenProtocolFramesCountAsDecoded) {
  const auto r = test::run_command(
      kExe + " replay " + kSource + "/examples/recordings/mill-turn-canopen-circle.log --machine " +
      kSource + "/examples/machines/mill-turn-canopen.json --format summary");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(R"("frames":2572,)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(R"("decoded_frames":2572,"unmapped_frames":0,)"), std::string::npos)
      << r.out;
  // A frame no one reads is still unmapped: a heartbeat of a node not on the bus.
  const std::string log = ::testing::TempDir() + "stranger.log";
  std::ofstream(log) << "(1.000000) can0 77F#05\n(1.000100) can0 080#\n";
  const auto s = test::run_command(kExe + " replay " + log + " --machine " + kSource +
                                   "/examples/machines/mill-turn-canopen.json --format summary");
  EXPECT_NE(s.out.find(R"("decoded_frames":1,"unmapped_frames":1,)"), std::string::npos) << s.out;
}

}  // namespace
}  // namespace toolpose::tools
