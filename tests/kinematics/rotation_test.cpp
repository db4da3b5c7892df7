#include "toolpose/kinematics/rotation.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <Eigen/LU>

#include "support/test_support.hpp"
#include "toolpose/kinematics/axis_angle.hpp"

namespace toolpose::kinematics {
namespace {

TEST(Rotation, ElementaryRotationsMatchTheirClosedForms) {
  const double a = 0.4, c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d Rx, Ry, Rz;
  Rx << 1, 0, 0, 0, c, -s, 0, s, c;
  Ry << c, 0, s, 0, 1, 0, -s, 0, c;
  Rz << c, -s, 0, s, c, 0, 0, 0, 1;
  EXPECT_TRUE(test::near(rot_x(a), Rx, 1e-16));
  EXPECT_TRUE(test::near(rot_y(a), Ry, 1e-16));
  EXPECT_TRUE(test::near(rot_z(a), Rz, 1e-16));
  // Right-handed: a quarter turn about z takes x to y.
  EXPECT_EQ(rot_z(std::acos(-1.0) / 2) * Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());
}

TEST(Rotation, SkewIsTheCrossProduct) {
  const Eigen::Vector3d v(1, -2, 3), w(0.5, 4, -1);
  EXPECT_TRUE(
      test::near(skew(v) * w,
                 Eigen::Vector3d(v.y() * w.z() - v.z() * w.y(), v.z() * w.x() - v.x() * w.z(),
                                 v.x() * w.y() - v.y() * w.x()),
                 1e-15));
  EXPECT_TRUE(test::near(skew(v).transpose(), -skew(v), 0));
}

TEST(Rotation, CheckAcceptsRotationsAndRefusesOthers) {
  EXPECT_EQ(check_rotation(rot_x(0.3) * rot_z(-2)), RotationCheck::valid);
  Eigen::Matrix3d mirror = Eigen::Matrix3d::Identity();
  mirror(2, 2) = -1;  // orthogonal, det = −1
  EXPECT_EQ(check_rotation(mirror), RotationCheck::reflection);
  EXPECT_EQ(check_rotation(rot_y(1) * mirror), RotationCheck::reflection);
  Eigen::Matrix3d scaled = 1.001 * rot_z(0.2);
  EXPECT_EQ(check_rotation(scaled), RotationCheck::not_orthogonal);
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(0, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(check_rotation(nan), RotationCheck::not_finite);
  // The tolerance is explicit: a drift of 1e-7 passes at 1e-6 and fails at 1e-9.
  Eigen::Matrix3d drift = rot_x(0.5);
  drift(0, 0) += 1e-7;
  EXPECT_EQ(check_rotation(drift, 1e-6), RotationCheck::valid);
  EXPECT_EQ(check_rotation(drift, 1e-9), RotationCheck::not_orthogonal);
  EXPECT_STREQ(to_string(RotationCheck::reflection), "a reflection (det = −1)");
}

TEST(Rotation, NearestRotationRepairsDrift) {
  // Ten thousand products of slightly perturbed rotations drift off SO(3).
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 10000; ++i) {
    Eigen::Matrix3d step = rodrigues(test::random_unit(), 0.01);
    step(0, 1) += 1e-7;
    R = R * step;
  }
  ASSERT_EQ(check_rotation(R), RotationCheck::not_orthogonal);
  const Eigen::Matrix3d fixed = nearest_rotation(R);
  EXPECT_EQ(check_rotation(fixed, 1e-12), RotationCheck::valid);
  // Projection of a rotation is itself.
  const Eigen::Matrix3d Q = rodrigues(Eigen::Vector3d(1, 2, 3), 2.5);
  EXPECT_TRUE(test::near(nearest_rotation(Q), Q, 1e-14));
  // A small perturbation comes back close to where it started.
  Eigen::Matrix3d noisy = Q;
  noisy(1, 2) += 1e-4;
  EXPECT_TRUE(test::near(nearest_rotation(noisy), Q, 1e-4));
  // A reflection projects onto a proper rotation, never onto another reflection.
  Eigen::Matrix3d mirror = Q;
  mirror.col(0) = -mirror.col(0);
  EXPECT_NEAR(nearest_rotation(mirror).determinant(), 1.0, 1e-12);
}

}  // namespace
}  // namespace toolpose::kinematics
