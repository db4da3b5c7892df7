#include "dh_command.hpp"

#include <gtest/gtest.h>

#include "support/test_support.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/dh.hpp"
#include "toolpose/machine/json_reader.hpp"

namespace toolpose::tools {
namespace {

Eigen::Vector3d vec(const nlohmann::ordered_json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

TEST(DhCommand, OutputSatisfiesTheFrameEquation) {
  // A spherical-wrist style chain: base z up, shoulder along y at height 300, elbow parallel.
  const auto out = dh_from_axes_text(R"({"axes": [
      {"point": [0, 0, 0], "direction": [0, 0, 1]},
      {"point": [0, 0, 300], "direction": [0, 1, 0]},
      {"point": [400, 0, 300], "direction": [0, 1, 0]}], "base_x": [1, 0, 0]})",
                                     "axes.json");
  EXPECT_EQ(out["convention"], "classic");
  ASSERT_EQ(out["joints"].size(), 2u);
  ASSERT_EQ(out["frames"].size(), 3u);
  EXPECT_EQ(out["joints"][0]["case"], "intersecting");
  EXPECT_EQ(out["joints"][1]["case"], "parallel");
  for (std::size_t i = 1; i < 3; ++i) {
    const auto& f0 = out["frames"][i - 1];
    const auto& f1 = out["frames"][i];
    kinematics::Transform prev;
    prev.R << vec(f0["x"]), vec(f0["y"]), vec(f0["z"]);
    prev.p = vec(f0["origin"]);
    const auto& jt = out["joints"][i - 1];
    const kinematics::DhParams p{kinematics::deg_to_rad(jt["theta"].get<double>()),
                                 jt["d"].get<double>(), jt["a"].get<double>(),
                                 kinematics::deg_to_rad(jt["alpha"].get<double>())};
    const kinematics::Transform next =
        prev * kinematics::dh_transform(kinematics::DhConvention::classic, p);
    EXPECT_TRUE(test::near(next.p, vec(f1["origin"]), 1e-9));
    EXPECT_TRUE(test::near(next.R.col(0), vec(f1["x"]), 1e-12));
    EXPECT_TRUE(test::near(next.R.col(2), vec(f1["z"]), 1e-12));
    EXPECT_GE(jt["a"].get<double>(), 0);
  }
  EXPECT_EQ(out["joints"][0]["d"], 300.0);
  EXPECT_EQ(out["joints"][1]["a"], 400.0);
}

std::string error_of(const std::string& text) {
  try {
    dh_from_axes_text(text, "axes.json");
  } catch (const machine::InputFileError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(DhCommand, BadInputNamesThePlace) {
  EXPECT_EQ(error_of(R"({"axes": []})"),
            "axes.json: axes: expected a non-empty array of axis lines");
  EXPECT_EQ(error_of(R"({"axes": [{"point": [0, 0, 0]}]})"),
            "axes.json: axes[0].direction: missing (required)");
  EXPECT_EQ(
      error_of(
          R"({"axes": [{"point": [0, 0, 0], "direction": [0, 0, 1]}, {"point": [0, 0], "direction": [0, 0, 1]}]})"),
      "axes.json: axes[1].point: expected an array of 3 numbers");
  EXPECT_EQ(error_of(R"({"axes": [{"point": [0, 0, 0], "direction": [0, 0, 0]}]})"),
            "axes.json: axes[0].direction: has zero length");
  EXPECT_EQ(
      error_of(R"({"axes": [{"point": [0, 0, 0], "direction": [0, 0, 1]}], "base_x": [0, 0, 3]})"),
      "axes.json: base_x: is zero or parallel to axes[0]: frame 0 needs an x axis across it");
  EXPECT_EQ(error_of(R"({"axis": []})"),
            "axes.json: axis: unknown key (expected one of: axes, base_x)");
}

}  // namespace
}  // namespace toolpose::tools
