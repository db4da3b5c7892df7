#include "toolpose/kinematics/axis_angle.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/LU>

#include "support/test_support.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/rotation.hpp"

namespace toolpose::kinematics {
namespace {

TEST(AxisAngle, RodriguesAboutCoordinateAxesIsTheElementaryRotation) {
  EXPECT_TRUE(test::near(rodrigues(Eigen::Vector3d::UnitX(), 0.7), rot_x(0.7), 1e-15));
  EXPECT_TRUE(test::near(rodrigues(Eigen::Vector3d::UnitY(), -1.2), rot_y(-1.2), 1e-15));
  EXPECT_TRUE(test::near(rodrigues(Eigen::Vector3d(0, 0, 5), 2.9), rot_z(2.9), 1e-15));
}

TEST(AxisAngle, RodriguesKeepsTheAxisAndIsARotation) {
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d n = test::random_unit();
    const double a = test::uniform(-7, 7);
    const Eigen::Matrix3d R = rodrigues(n, a);
    EXPECT_EQ(check_rotation(R, 1e-14), RotationCheck::valid);
    EXPECT_TRUE(test::near(R * n, n, 1e-14));
    // R(n̂, α) = R(−n̂, −α)
    EXPECT_TRUE(test::near(R, rodrigues(-n, -a), 1e-15));
    // The perpendicular part turns by α: cos α = u·Ru for u ⊥ n.
    const Eigen::Vector3d u = n.unitOrthogonal();
    EXPECT_NEAR(u.dot(R * u), std::cos(a), 1e-14);
  }
  EXPECT_THROW(rodrigues(Eigen::Vector3d::Zero(), 1), std::invalid_argument);
}

TEST(AxisAngle, InverseRoundTripsIncludingBothEnds) {
  const double angles[] = {1e-12, 1e-8, 1e-4, 0.5, 2.0, kPi - 1e-4, kPi - 1e-8, kPi - 1e-12, kPi};
  for (double a : angles) {
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d n = test::random_unit();
      const Eigen::Matrix3d R = rodrigues(n, a);
      const AxisAngle back = axis_angle_from_matrix(R);
      EXPECT_GE(back.angle_rad, 0.0);
      EXPECT_LE(back.angle_rad, kPi);
      EXPECT_NEAR(back.angle_rad, a, 1e-14 + 1e-14 * a) << a;
      EXPECT_NEAR(back.axis.norm(), 1.0, 1e-15);
      EXPECT_TRUE(test::near(rodrigues(back.axis, back.angle_rad), R, 2e-15)) << a;
      // The axis is n̂, or −n̂ only at α = π where both are the same rotation.
      if (a > 1e-6 && a < kPi - 1e-6) {
        EXPECT_TRUE(test::near(back.axis, n, 1e-9)) << a;
      }
    }
  }
}

TEST(AxisAngle, IdentityHasAngleZeroAndAxisZ) {
  const AxisAngle aa = axis_angle_from_matrix(Eigen::Matrix3d::Identity());
  EXPECT_EQ(aa.angle_rad, 0.0);
  EXPECT_EQ(aa.axis, Eigen::Vector3d::UnitZ());
}

TEST(AxisAngle, HalfTurnAxisHasCanonicalSign) {
  const AxisAngle aa = axis_angle_from_matrix(rodrigues(Eigen::Vector3d(-1, 1, 0), kPi));
  EXPECT_NEAR(aa.angle_rad, kPi, 1e-15);
  EXPECT_TRUE(test::near(aa.axis, Eigen::Vector3d(1, -1, 0).normalized(), 1e-15));
}

}  // namespace
}  // namespace toolpose::kinematics
