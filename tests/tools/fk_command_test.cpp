#include "fk_command.hpp"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace toolpose::tools {
namespace {

const std::string kExamples = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/";

std::string fk(FkOptions options) {
  std::ostringstream out, err;
  EXPECT_EQ(run_fk(options, {out, err}), Exit::success);
  return out.str();
}

TEST(FkCommand, PrintsTheContractExampleExactly) {
  FkOptions o;
  o.assignments = {"X=40", "Y=5", "C=90"};
  EXPECT_EQ(
      fk(o),
      R"({"machine":"mill-turn-xyc","reference_frame":"spindle","tool_frame":"tool",)"
      R"("position":[5.0,-40.0,0.0],"rotation_matrix":[[0.0,1.0,0.0],[0.0,0.0,1.0],[1.0,0.0,0.0]],)"
      R"("quaternion":[0.5,-0.5,-0.5,-0.5],"euler":{"order":"ZYX","angles":[-90.0,-90.0,0.0]},)"
      R"("axis_angle":{"axis":[-0.5773502691896258,-0.5773502691896258,-0.5773502691896258],"angle":120.0},)"
      R"("tool_axis":[0.0,1.0,0.0],"joints":{"C":{"value":90.0,"unit":"deg","within_limits":true},)"
      R"("X":{"value":40.0,"unit":"mm","within_limits":true},"Y":{"value":5.0,"unit":"mm","within_limits":true}},)"
      R"("valid":true})"
      "\n");
}

TEST(FkCommand, LeavesOutSequenceAndTime) {
  FkOptions o;
  o.assignments = {"X=1", "Y=2", "C=3"};
  const auto j = nlohmann::json::parse(fk(o));
  EXPECT_FALSE(j.contains("sequence"));
  EXPECT_FALSE(j.contains("time"));
  EXPECT_FALSE(j.contains("timestamp_ns"));
  EXPECT_FALSE(j["joints"]["X"].contains("stale"));
}

TEST(FkCommand, OtherMachineAndEulerOrder) {
  FkOptions o;
  o.machine_path = kExamples + "arm-6r-dh.json";
  o.euler_order = "313";
  o.assignments = {"q1=0", "q2=-90", "q3=0", "q4=-90", "q5=0", "q6=0"};
  const auto j = nlohmann::json::parse(fk(o));
  EXPECT_EQ(j["machine"], "ur5-like-6r");
  EXPECT_EQ(j["euler"]["order"], "ZXZ");
  EXPECT_NEAR(j["position"][2].get<double>(), 1001.059, 1e-9);
}

std::string usage_error(FkOptions o) {
  std::ostringstream out, err;
  try {
    run_fk(o, {out, err});
  } catch (const UsageError& e) {
    EXPECT_TRUE(out.str().empty());
    return e.what();
  }
  return "(no error)";
}

TEST(FkCommand, UsageErrorsNameTheJoint) {
  FkOptions o;
  o.assignments = {"X=40", "Y=5"};
  EXPECT_EQ(usage_error(o), "missing joint 'C' (every movable joint needs a value: C, X, Y)");
  o.assignments = {"X=40", "Y=5", "C=90", "Q=1"};
  EXPECT_EQ(usage_error(o), "unknown joint 'Q' for machine 'mill-turn-xyc' (joints: C, X, Y)");
  o.assignments = {"X=40", "Y=5", "C=ninety"};
  EXPECT_EQ(usage_error(o), "'C=ninety': 'ninety' is not a finite number");
  o.assignments = {"X=40", "X=41", "Y=5", "C=90"};
  EXPECT_EQ(usage_error(o), "joint 'X' is given twice");
  o.assignments = {"X40"};
  EXPECT_EQ(usage_error(o), "'X40': expected NAME=VALUE (joints: C, X, Y)");
  o.assignments = {"X=40", "Y=5", "C=90"};
  o.euler_order = "XXY";
  EXPECT_EQ(usage_error(o), "--euler: unknown order 'XXY'");
}

}  // namespace
}  // namespace toolpose::tools

namespace toolpose::tools {
namespace {

// Joint names come from machine files: every one written into JSON is escaped.
TEST(FkCommand, JointNamesAreEscapedInJson) {
  const std::string path = ::testing::TempDir() + "quoted-joint.json";
  {
    std::ofstream f(path);
    f << R"({"format": "toolpose-machine/1", "name": "odd \"names\"", "reference_frame": "base",
             "tool_frame": "tool", "joints": [
               {"name": "Y\"q\\", "type": "prismatic", "parent": "base", "child": "tool", "axis": [0, 1, 0]}]})";
  }
  FkOptions o;
  o.machine_path = path;
  o.assignments = {"Y\"q\\=2"};
  const auto j = nlohmann::json::parse(fk(o));  // throws on invalid JSON
  EXPECT_EQ(j["machine"], "odd \"names\"");
  EXPECT_EQ(j["joints"]["Y\"q\\"]["value"], 2.0);
  EXPECT_EQ(j["position"].dump(), "[0.0,2.0,0.0]");
}

}  // namespace
}  // namespace toolpose::tools
