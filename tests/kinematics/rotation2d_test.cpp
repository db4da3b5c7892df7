#include "toolpose/kinematics/rotation2d.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "support/test_support.hpp"

namespace toolpose::kinematics {
namespace {

TEST(Rotation2d, MatrixIsTheClosedForm) {
  const double a = 0.7;
  Eigen::Matrix2d expected;
  expected << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  EXPECT_TRUE(test::near(rotation2d_matrix(a), expected, 1e-16));
}

TEST(Rotation2d, ComplexMultiplicationEqualsTheMatrix) {
  for (int i = 0; i < 1000; ++i) {
    const double a = test::uniform(-10, 10);
    const Eigen::Vector2d p(test::uniform(-100, 100), test::uniform(-100, 100));
    const std::complex<double> z = rotation2d_complex(a);
    EXPECT_NEAR(std::abs(z), 1.0, 1e-15);
    EXPECT_TRUE(test::near(rotate2d(z, p), rotation2d_matrix(a) * p, 1e-12));
    EXPECT_TRUE(test::near(rotation2d_from_complex(z), rotation2d_matrix(a), 1e-16));
    EXPECT_EQ(complex_from_rotation2d(rotation2d_matrix(a)), z);
  }
}

TEST(Rotation2d, CompositionAddsAngles) {
  const double a = 0.3, b = -1.9;
  EXPECT_TRUE(
      test::near(rotation2d_matrix(a) * rotation2d_matrix(b), rotation2d_matrix(a + b), 1e-15));
  const std::complex<double> z = rotation2d_complex(a) * rotation2d_complex(b);
  EXPECT_NEAR(std::arg(z), a + b, 1e-15);
  EXPECT_NEAR(rotation2d_angle(rotation2d_matrix(a + b)), a + b, 1e-15);
}

TEST(Rotation2d, QuarterTurnIsExact) {
  // e^{iπ/2} = i: (x, y) → (−y, x).
  EXPECT_EQ(rotation2d_complex(std::acos(-1.0) / 2), std::complex<double>(0, 1));
  EXPECT_EQ(rotate2d(rotation2d_complex(std::acos(-1.0) / 2), {3, 4}), Eigen::Vector2d(-4, 3));
}

}  // namespace
}  // namespace toolpose::kinematics
