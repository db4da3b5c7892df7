#include "toolpose/machine/pose.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "support/test_support.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose_json.hpp"

namespace toolpose::machine {
namespace {

const std::string kExamples = std::string(TOOLPOSE_SOURCE_DIR) + "/examples/machines/";
constexpr double kDeg = 3.14159265358979323846 / 180;

// Independent 4×4 building blocks, written with std::cos/std::sin directly.
Eigen::Matrix4d Rx(double deg) {
  const double c = std::cos(deg * kDeg), s = std::sin(deg * kDeg);
  Eigen::Matrix4d M;
  M << 1, 0, 0, 0, 0, c, -s, 0, 0, s, c, 0, 0, 0, 0, 1;
  return M;
}
Eigen::Matrix4d Ry(double deg) {
  const double c = std::cos(deg * kDeg), s = std::sin(deg * kDeg);
  Eigen::Matrix4d M;
  M << c, 0, s, 0, 0, 1, 0, 0, -s, 0, c, 0, 0, 0, 0, 1;
  return M;
}
Eigen::Matrix4d Rz(double deg) {
  const double c = std::cos(deg * kDeg), s = std::sin(deg * kDeg);
  Eigen::Matrix4d M;
  M << c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  return M;
}
Eigen::Matrix4d T(double x, double y, double z) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topRightCorner<3, 1>() << x, y, z;
  return M;
}

Pose solve(const Machine& m, const std::vector<double>& values,
           kinematics::EulerOrder order = kinematics::EulerOrder::ZYX) {
  PoseSolver solver(m);
  Pose pose;
  solver.solve(values, order, pose);
  return pose;
}

TEST(Pose, ContractExampleIsExact) {
  // docs/interface.md's example: X = 40, Y = 5, C = 90 (values in machine order C, X, Y).
  const Pose p = solve(default_machine(), {90, 40, 5});
  EXPECT_EQ(p.T_reference_tool.p, Eigen::Vector3d(5, -40, 0));
  Eigen::Matrix3d R;
  R << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  EXPECT_EQ(p.T_reference_tool.R, R);
  EXPECT_EQ(Eigen::Vector4d(p.quaternion.w(), p.quaternion.x(), p.quaternion.y(), p.quaternion.z()),
            Eigen::Vector4d(0.5, -0.5, -0.5, -0.5));
  EXPECT_EQ(p.tool_axis(), Eigen::Vector3d(0, 1, 0));
  EXPECT_TRUE(p.within_limits);
  const auto j = nlohmann::json::parse(fk_pose_json(default_machine(), p));
  EXPECT_EQ(j["euler"]["angles"].dump(), "[-90.0,-90.0,0.0]");
  EXPECT_EQ(j["axis_angle"]["angle"].dump(), "120.0");
  EXPECT_EQ(j["axis_angle"]["axis"].dump(),
            "[-0.5773502691896258,-0.5773502691896258,-0.5773502691896258]");
  EXPECT_EQ(j["position"].dump(), "[5.0,-40.0,0.0]");  // no −0
}

TEST(Pose, DefaultMachineMatchesHandMultipliedChain) {
  const Machine& m = default_machine();
  for (int i = 0; i < 200; ++i) {
    const double C = test::uniform(-720, 720), X = test::uniform(-10, 300),
                 Y = test::uniform(-60, 60);
    const Eigen::Matrix4d expected = Rz(C).inverse() * T(X, 0, 0) * T(0, Y, 0) * Ry(-90);
    EXPECT_TRUE(test::near(solve(m, {C, X, Y}).T_reference_tool.matrix(), expected, 1e-11));
  }
}

TEST(Pose, FiveAxisMachineMatchesHandMultipliedChain) {
  const Machine m = load_machine_file(kExamples + "mill-turn-xyzbc.json");
  ASSERT_EQ(m.values.size(), 5u);  // C, X, Y, Z, B
  for (int i = 0; i < 200; ++i) {
    const double C = test::uniform(-180, 180), X = test::uniform(0, 300),
                 Y = test::uniform(-80, 80), Z = test::uniform(-200, 600),
                 B = test::uniform(-110, 110);
    const Eigen::Matrix4d T_base_tool = T(X, 0, 0) * T(0, Y, 0) * T(0, 0, 250) * T(0, 0, Z) *
                                        T(80, 0, 0) * Rz(0.5) * Ry(B) * T(-120, 0, 0) * Ry(-90);
    const Eigen::Matrix4d expected = Rz(C).inverse() * T_base_tool;
    EXPECT_TRUE(test::near(solve(m, {C, X, Y, Z, B}).T_reference_tool.matrix(), expected, 1e-10));
  }
}

TEST(Pose, DhArmMatchesHandMultipliedClassicDh) {
  const Machine m = load_machine_file(kExamples + "arm-6r-dh.json");
  const double a[] = {0, -425, -392.25, 0, 0, 0};
  const double alpha[] = {90, 0, 0, 90, -90, 0};
  const double d[] = {89.159, 0, 0, 109.15, 94.65, 82.3};
  for (int n = 0; n < 200; ++n) {
    std::vector<double> q(6);
    Eigen::Matrix4d expected = Eigen::Matrix4d::Identity();
    for (int i = 0; i < 6; ++i) {
      q[i] = test::uniform(-360, 360);
      expected = expected * Rz(q[i]) * T(0, 0, d[i]) * T(a[i], 0, 0) * Rx(alpha[i]);
    }
    EXPECT_TRUE(test::near(solve(m, q).T_reference_tool.matrix(), expected, 1e-10));
  }
  // The straight-up pose of the UR5: hand-added link lengths.
  const Pose up = solve(m, {0, -90, 0, -90, 0, 0});
  EXPECT_TRUE(test::near(up.T_reference_tool.p, Eigen::Vector3d(0, -191.45, 1001.059), 1e-9));
}

TEST(Pose, LimitsAreReportedNotClamped) {
  const Pose p = solve(default_machine(), {0, 400, -70});
  EXPECT_FALSE(p.within_limits);
  EXPECT_TRUE(p.values_in_limits[0]);                             // C: continuous
  EXPECT_FALSE(p.values_in_limits[1]);                            // X = 400 > 300
  EXPECT_FALSE(p.values_in_limits[2]);                            // Y = −70 < −60
  EXPECT_EQ(p.T_reference_tool.p, Eigen::Vector3d(400, -70, 0));  // the real value, not a clamp
  const auto j = nlohmann::json::parse(fk_pose_json(default_machine(), p));
  EXPECT_EQ(j["valid"], false);
  EXPECT_EQ(j["joints"]["X"]["within_limits"], false);
  EXPECT_EQ(j["joints"]["C"]["within_limits"], true);
}

TEST(Pose, EulerOrderIsSelectable) {
  const Pose p = solve(default_machine(), {90, 40, 5}, kinematics::EulerOrder::ZXZ);
  const Eigen::Matrix3d R = kinematics::euler_to_matrix(kinematics::EulerOrder::ZXZ, p.euler_rad);
  EXPECT_TRUE(test::near(R, p.T_reference_tool.R, 1e-15));
  EXPECT_EQ(nlohmann::json::parse(fk_pose_json(default_machine(), p))["euler"]["order"], "ZXZ");
}

}  // namespace
}  // namespace toolpose::machine

namespace toolpose::machine {
namespace {

// What append_number must write: the shortest round trip as std::to_chars writes it, with ".0"
// after digits alone (a JSON number that reads back as a double).
std::string reference(double v) {
  char buf[40];
  const auto end = std::to_chars(buf, buf + sizeof buf, v + 0.0).ptr;
  std::string s(buf, end);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

// append_number's whole-number path writes what the shortest round trip (std::to_chars) writes,
// with ".0" after digits alone: every whole number around its bound, and doubles near them.
TEST(PoseJsonNumbers, WholeNumbersAreTheShortestRoundTrip) {
  std::string out;
  for (double v = -100010; v <= 100010; v += 1) {
    for (double x : {v, std::nextafter(v, 1e9), std::nextafter(v, -1e9), v / 8, v * 1e-3}) {
      out.clear();
      append_number(out, x);
      ASSERT_EQ(out, reference(x)) << x;
    }
  }
  for (double x : {-0.0, 1e5, -1e5, 1e15, 1e16, 123456789012345678.0, 5e-324, 1e300}) {
    out = "[";
    append_number(out, x);
    EXPECT_EQ(out, "[" + reference(x)) << x;
  }
  out.clear();
  append_number(out, std::nan(""));
  EXPECT_EQ(out, "null");
}

// Every other double goes through fmt's Dragonbox digits and toolpose's layout of them: held to
// std::to_chars over random bit patterns (every magnitude, subnormals included), random
// decimals of the sizes a pose has, and the edges of fixed against scientific.
TEST(PoseJsonNumbers, EveryDoubleIsWrittenAsToCharsWritesIt) {
  std::mt19937_64 random(20261217);
  std::uniform_real_distribution<double> pose_like(-2000, 2000);
  std::string out;
  auto check = [&](double v) {
    if (!std::isfinite(v)) return;
    out.clear();
    append_number(out, v);
    ASSERT_EQ(out, reference(v)) << std::hexfloat << v;
  };
  for (int i = 0; i < 2'000'000; ++i) {
    check(std::bit_cast<double>(random()));
    check(pose_like(random));
    check(pose_like(random) * 1e-6);
  }
  for (int exponent = -330; exponent <= 310; ++exponent) {
    for (double mantissa : {1.0, 1.5, 9.999999999999999, 1.2345678901234567, 5.0, 2.5e-3}) {
      const double v = mantissa * std::pow(10.0, exponent);
      check(v);
      check(-v);
      check(std::nextafter(v, 0.0));
      check(std::nextafter(v, 1e308));
    }
  }
  for (double v : {1e5, 1e16, 1e17, 1e21, 1e22, 1e23, 123456.0, 1e-4, 1e-5, 0.001, 5e-324,
                   2.2250738585072014e-308, 1.7976931348623157e308, 0.1, 0.3, 100000.5}) {
    check(v);
    check(-v);
  }
}

}  // namespace
}  // namespace toolpose::machine
