#include "fk_command.hpp"

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "options.hpp"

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

// fk's numbers for a machine file at the given values, as JSON.
nlohmann::json fk_at(const std::string& machine, const std::vector<std::string>& names,
                     const std::vector<double>& values, std::vector<std::string> extra = {}) {
  FkOptions o;
  o.machine_path = machine;
  for (std::size_t i = 0; i < names.size(); ++i) {
    std::ostringstream a;
    a.precision(17);
    a << names[i] << '=' << values[i];
    o.assignments.push_back(a.str());
  }
  for (const std::string& e : extra) {
    if (e == "--jacobian") {
      o.jacobian = true;
    } else {
      o.rates.push_back(e);
    }
  }
  return nlohmann::json::parse(fk(o));
}

Eigen::Vector3d vec(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

Eigen::Matrix3d mat(const nlohmann::json& j) {
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = j[r][c].get<double>();
  return R;
}

TEST(FkCommand, JacobianAndRateAgreeWithCentralDifferencesOnEveryExampleMachine) {
  // docs/interface.md, "Velocity and feed": `fk --jacobian` against central differences of fk's
  // own positions and rotations, to 1e-6 relative; `--rate` equals J · rates.
  std::vector<std::string> machines = {""};
  for (const auto& e : std::filesystem::directory_iterator(kExamples)) {
    if (e.path().extension() == ".json" || e.path().extension() == ".urdf") {
      machines.push_back(e.path().string());
    }
  }
  ASSERT_GE(machines.size(), 5u);
  for (const char* urdf : {"arm.urdf"}) {  // URDF machines (mimic joints: urdf_kdl_test.py)
    machines.push_back(std::string(TOOLPOSE_SOURCE_DIR) + "/tests/data/urdf/" + urdf);
  }
  std::mt19937 rng(7);
  for (const std::string& machine : machines) {
    const auto m = select_machine(machine);
    std::vector<std::string> names;
    std::vector<double> values;
    for (const auto& v : m->values) {
      names.push_back(v.name);
      double lo = -90, hi = 90;
      if (v.limits) lo = v.limits->lower, hi = v.limits->upper;
      values.push_back(std::uniform_real_distribution<>(lo, hi)(rng) * 0.9);
    }
    const auto at = fk_at(machine, names, values, {"--jacobian"});
    const auto& J = at["jacobian"];
    ASSERT_EQ(J.size(), 6u) << machine;
    const Eigen::Matrix3d R = mat(at["rotation_matrix"]);
    std::vector<std::string> rates;
    Eigen::Matrix<double, 6, 1> expected = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::size_t k = 0; k < names.size(); ++k) {
      const double h = 1e-4;
      std::vector<double> plus = values, minus = values;
      plus[k] += h;
      minus[k] -= h;
      const auto p = fk_at(machine, names, plus), n = fk_at(machine, names, minus);
      const Eigen::Vector3d dp = (vec(p["position"]) - vec(n["position"])) / (2 * h);
      const Eigen::Matrix3d W = (mat(p["rotation_matrix"]) - mat(n["rotation_matrix"])) / (2 * h) *
                                R.transpose() * (180 / 3.141592653589793);
      const Eigen::Vector3d w((W(2, 1) - W(1, 2)) / 2, (W(0, 2) - W(2, 0)) / 2,
                              (W(1, 0) - W(0, 1)) / 2);
      Eigen::Matrix<double, 6, 1> numeric;
      numeric << dp, w;
      double scale = 1;
      for (int r = 0; r < 6; ++r) scale = std::max(scale, std::abs(J[r][k].get<double>()));
      for (int r = 0; r < 6; ++r) {
        EXPECT_NEAR(J[r][k].get<double>(), numeric[r], 1e-6 * scale)
            << machine << " row " << r << " column " << names[k];
      }
      const double rate = static_cast<double>(k) + 0.5;
      rates.push_back(names[k] + "=" + std::to_string(rate));
      for (int r = 0; r < 6; ++r) expected[r] += J[r][k].get<double>() * rate;
    }
    const auto v = fk_at(machine, names, values, rates)["velocity"];
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(v["linear"][r].get<double>(), expected[r], 1e-9 * (1 + std::abs(expected[r])));
      EXPECT_NEAR(v["angular"][r].get<double>(), expected[3 + r],
                  1e-9 * (1 + std::abs(expected[3 + r])));
    }
    EXPECT_NEAR(v["feed"].get<double>(), expected.head<3>().norm() * 60, 1e-6);
  }
}

TEST(FkCommand, FramePairsAndRatesAreCheckedByName) {
  FkOptions o;
  o.assignments = {"X=40", "Y=5", "C=90"};
  o.reference = "base";
  o.tool = "y_slide";
  auto j = nlohmann::json::parse(fk(o));
  EXPECT_EQ(j["reference_frame"], "base");
  EXPECT_EQ(j["tool_frame"], "y_slide");
  EXPECT_EQ(j["position"], nlohmann::json::parse("[40.0,5.0,0.0]"));
  EXPECT_FALSE(j.contains("velocity"));  // no --rate
  o.reference = "nope";
  std::ostringstream out, err;
  try {
    run_fk(o, {out, err});
    ADD_FAILURE() << "an unknown frame must be a usage error";
  } catch (const UsageError& e) {
    EXPECT_STREQ(
        e.what(),
        "--reference: unknown frame 'nope' (frames: base, spindle, x_slide, y_slide, tool)");
  }
  o.reference = "";
  o.rates = {"Q=1"};
  EXPECT_THROW(run_fk(o, {out, err}), UsageError);
  o.rates = {"X=1", "X=2"};
  EXPECT_THROW(run_fk(o, {out, err}), UsageError);
  o.rates = {"C=360"};
  j = nlohmann::json::parse(fk(o));
  // C turning at one revolution per second with the tool at √(40² + 5²) mm from its axis.
  EXPECT_NEAR(j["velocity"]["feed"].get<double>(), 2 * 3.141592653589793 * std::hypot(40, 5) * 60,
              1e-9);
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

namespace toolpose::tools {
namespace {

// docs/interface.md, "Tools": the tip at the tool's offset after the mount; 0 and unknown tools
// at the mount, an unknown one invalid.
TEST(FkCommand, ToolNumberPutsTheTipAtTheToolsOffset) {
  auto fk = [](std::optional<std::int32_t> tool) {
    FkOptions o;
    o.machine_path = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/mill-turn-5axis.json";
    o.assignments = {"X=0", "Y=0", "Z=0", "B=0", "C=0"};
    o.tool_number = tool;
    std::ostringstream out, err;
    EXPECT_EQ(run_fk(o, {out, err}), Exit::success);
    return nlohmann::json::parse(out.str());
  };
  const auto none = fk(std::nullopt), zero = fk(0), two = fk(2), unknown = fk(99);
  EXPECT_EQ(none, zero);
  EXPECT_EQ(zero["tool"], nlohmann::json::parse(R"({"number": 0, "known": true})"));
  // The mount frame looks along −z of the spindle frame: a longer tool reaches lower (along −z
  // but for the head's 0.004° mounting error: cos(0.004°) · 120.25 differs by 3e-7 mm).
  EXPECT_NEAR(two["position"][2].get<double>(), zero["position"][2].get<double>() - 120.25, 1e-6);
  EXPECT_EQ(two["tool"]["comment"], "6.8 mm drill for M8");
  EXPECT_TRUE(two["valid"]);
  EXPECT_EQ(unknown["position"], zero["position"]);
  EXPECT_EQ(unknown["tool"], nlohmann::json::parse(R"({"number": 99, "known": false})"));
  EXPECT_FALSE(unknown["valid"]);
}

// --channel (docs/interface.md, "Channels and buses"): the channel's tool and reference, its
// joints the values to give; the pose names the channel.
TEST(FkCommand, AChannelsPoseTakesOnlyItsJoints) {
  FkOptions o;
  o.machine_path = std::string(TOOLPOSE_SOURCE_DIR) + "/tests/data/machines/twin/twin.json";
  o.channel = "lower";
  o.assignments = {"C1=0", "W=400", "C2=0", "Z2=250", "X2=80"};
  const auto pose = nlohmann::ordered_json::parse(fk(o));
  EXPECT_EQ(pose["channel"], "lower");
  EXPECT_EQ(pose["reference_frame"], "main_spindle");  // before the selector: the first frame
  EXPECT_EQ(pose["tool_frame"], "turret");
  EXPECT_EQ(pose["position"].dump(), "[80.0,0.0,250.0]");
  EXPECT_EQ(pose["joints"].size(), 5u);
  // The sub-spindle, turned over and 1300 mm along Z: the turret seen from its face.
  o.reference = "sub_spindle";
  EXPECT_EQ(nlohmann::ordered_json::parse(fk(o))["position"].dump(), "[-80.0,0.0,1050.0]");
  // The first channel by default; X1 is not one of the lower channel's joints.
  FkOptions upper;
  upper.machine_path = o.machine_path;
  upper.assignments = {"C1=0", "X1=50", "B1=0"};
  EXPECT_EQ(nlohmann::ordered_json::parse(fk(upper))["channel"], "upper");
  o.assignments.push_back("X1=1");
  std::ostringstream out, err;
  EXPECT_THROW(run_fk(o, {out, err}), UsageError);
  o.channel = "middle";
  EXPECT_THROW(run_fk(o, {out, err}), UsageError);
}

}  // namespace
}  // namespace toolpose::tools
