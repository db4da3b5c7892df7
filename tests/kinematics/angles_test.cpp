#include "toolpose/kinematics/angles.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "support/test_support.hpp"

namespace toolpose::kinematics {
namespace {

TEST(Angles, DegreesAndRadiansAreExactAtQuarterTurns) {
  EXPECT_EQ(deg_to_rad(90), kHalfPi);
  EXPECT_EQ(deg_to_rad(180), kPi);
  EXPECT_EQ(deg_to_rad(-90), -kHalfPi);
  EXPECT_EQ(rad_to_deg(kHalfPi), 90.0);
  EXPECT_EQ(rad_to_deg(kPi), 180.0);
  EXPECT_EQ(rad_to_deg(-kPi), -180.0);
}

TEST(Angles, SinCosIsExactAtQuarterTurns) {
  const double turns[] = {0, kHalfPi, kPi, 3 * kHalfPi, 2 * kPi, -kHalfPi, -kPi, -2 * kPi};
  const double sin_expected[] = {0, 1, 0, -1, 0, -1, 0, 0};
  const double cos_expected[] = {1, 0, -1, 0, 1, 0, -1, 1};
  for (int i = 0; i < 8; ++i) {
    const SinCos sc = sin_cos(turns[i]);
    EXPECT_EQ(sc.sin, sin_expected[i]) << turns[i];
    EXPECT_EQ(sc.cos, cos_expected[i]) << turns[i];
  }
}

TEST(Angles, SinCosAgreesWithTheLibraryElsewhere) {
  for (int i = 0; i < 10000; ++i) {
    const double a = test::uniform(-20, 20);
    const SinCos sc = sin_cos(a);
    EXPECT_NEAR(sc.sin, std::sin(a), 4e-16) << a;
    EXPECT_NEAR(sc.cos, std::cos(a), 4e-16) << a;
  }
}

// Within ±π/4 no reduction happens, so this is the polynomial kernels alone: within one ulp of the
// library everywhere, across the whole range including the tiniest angles and the interval ends.
TEST(Angles, SinCosIsWithinOneUlpOfTheLibraryOnTheKernelInterval) {
  auto ulps = [](double a, double b) {
    return std::abs(a - b) / (std::nextafter(std::abs(b), INFINITY) - std::abs(b));
  };
  std::vector<double> angles = {0.0, 1e-300, 1e-20,   1e-8,
                                0.1, 0.5,    kPi / 4, std::nextafter(kPi / 4, 0)};
  for (int i = 0; i < 200000; ++i) angles.push_back(test::uniform(0, kPi / 4));
  for (int e = -60; e <= 0; ++e) angles.push_back(std::ldexp(test::uniform(0.5, 0.78), e));
  for (double a : angles) {
    for (double x : {a, -a}) {
      const SinCos sc = sin_cos(x);
      if (x == 0) {
        EXPECT_EQ(sc.sin, 0.0);
        EXPECT_EQ(sc.cos, 1.0);
        continue;
      }
      ASSERT_LE(ulps(sc.sin, std::sin(x)), 1.0) << x;
      ASSERT_LE(ulps(sc.cos, std::cos(x)), 1.0) << x;
    }
  }
}

TEST(Angles, WrapAndUnwrap) {
  EXPECT_EQ(wrap_deg(270), -90);
  EXPECT_EQ(wrap_deg(-190), 170);
  EXPECT_EQ(wrap_deg(720.5), 0.5);
  for (double a : {180.0, -180.0, 0.0, 90.5, -179.999, 180.0000001, 540.0, -540.0}) {
    EXPECT_EQ(wrap_deg(a), std::remainder(a, 360.0)) << a;
  }
  EXPECT_NEAR(wrap_rad(3 * kPi / 2), -kHalfPi, 1e-15);
  // Continuous axes: the representative nearest the previous value, never a jump of 2π.
  EXPECT_NEAR(unwrap_near(-kPi + 0.1, kPi - 0.1), kPi + 0.1, 1e-12);
  EXPECT_NEAR(unwrap_near(0.2, 10 * kPi), 10 * kPi + 0.2, 1e-12);
}

}  // namespace
}  // namespace toolpose::kinematics
