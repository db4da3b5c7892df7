#include "toolpose/kinematics/mill_turn_ik.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "support/test_support.hpp"
#include "toolpose/kinematics/angles.hpp"

namespace toolpose::kinematics {
namespace {

TEST(MillTurnIk, PolarSolutionReachesTheTarget) {
  const MillTurnGeometry g;  // the default machine: tip at the base origin, no Z
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d p(test::uniform(-200, 200), test::uniform(-200, 200), 0);
    const MillTurnSolution s = solve_polar(g, p, test::uniform(-10, 10));
    ASSERT_EQ(s.status, IkStatus::ok);
    EXPECT_EQ(s.axes.y_mm, 0);
    EXPECT_NEAR(s.axes.x_mm, p.head<2>().norm(), 1e-12);
    EXPECT_TRUE(test::near(tool_tip_in_spindle(g, s.axes), p, 1e-12));
  }
}

TEST(MillTurnIk, HandWorkedPolarCase) {
  // Target (0, 40) in the spindle: turn it by −90° onto +x, X = 40.
  const MillTurnSolution s = solve_polar({}, {0, 40, 0}, 0);
  EXPECT_NEAR(rad_to_deg(s.axes.c_rad), -90, 1e-12);
  EXPECT_NEAR(s.axes.x_mm, 40, 1e-12);
}

TEST(MillTurnIk, YAxisSolutionForAGivenC) {
  MillTurnGeometry g;
  g.tip_offset = {5, -2, 30};
  g.has_z = true;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d p(test::uniform(-200, 200), test::uniform(-200, 200),
                            test::uniform(0, 100));
    const double c = test::uniform(-7, 7);
    const MillTurnSolution s = solve_for_c(g, p, c);
    ASSERT_EQ(s.status, IkStatus::ok);
    EXPECT_EQ(s.axes.c_rad, c);
    EXPECT_TRUE(test::near(tool_tip_in_spindle(g, s.axes), p, 1e-12));
  }
}

TEST(MillTurnIk, OffsetToolPolarSolutionKeepsYAtZero) {
  MillTurnGeometry g;
  g.tip_offset = {0, 12, 0};  // a tool 12 mm off the centre line
  const Eigen::Vector3d p(30, -50, 0);
  const MillTurnSolution s = solve_polar(g, p, 0);
  ASSERT_EQ(s.status, IkStatus::ok);
  EXPECT_EQ(s.axes.y_mm, 0);
  EXPECT_TRUE(test::near(tool_tip_in_spindle(g, s.axes), p, 1e-12));
  // Inside the tool's offset circle no C reaches the target with Y = 0.
  EXPECT_EQ(solve_polar(g, {5, 5, 0}, 0).status, IkStatus::unreachable);
}

TEST(MillTurnIk, CIsContinuousAcrossTheHalfTurn) {
  // Walk a circle three times: C must never jump by more than one step.
  double c = 0;
  double previous = 0;
  for (int i = 0; i <= 3000; ++i) {
    const double phi = 2 * kPi * 3 * i / 3000.0;
    const MillTurnSolution s = solve_polar({}, {50 * std::cos(phi), 50 * std::sin(phi), 0}, c);
    ASSERT_EQ(s.status, IkStatus::ok);
    if (i > 0) {
      EXPECT_LT(std::abs(s.axes.c_rad - previous), 0.01);
    }
    previous = c = s.axes.c_rad;
  }
  EXPECT_NEAR(c, -6 * kPi, 1e-9);  // three turns the other way, unwrapped
}

TEST(MillTurnIk, PoleKeepsThePreviousC) {
  const MillTurnSolution s = solve_polar({}, {0, 0, 0}, 1.25);
  EXPECT_EQ(s.status, IkStatus::pole);
  EXPECT_EQ(s.axes.c_rad, 1.25);
  EXPECT_NEAR(s.axes.x_mm, 0, 1e-15);
}

TEST(MillTurnIk, HeightNeedsAZSlide) {
  EXPECT_EQ(solve_polar({}, {10, 0, 5}, 0).status, IkStatus::unreachable);
  EXPECT_EQ(solve_for_c({}, {10, 0, 5}, 0).status, IkStatus::unreachable);
}

}  // namespace
}  // namespace toolpose::kinematics
