#include "toolpose/kinematics/quaternion.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "support/test_support.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/axis_angle.hpp"
#include "toolpose/kinematics/rotation.hpp"

namespace toolpose::kinematics {
namespace {

Quaternion random_quat() {
  std::normal_distribution<> n;
  return quat_normalized(
      Quaternion(n(test::rng()), n(test::rng()), n(test::rng()), n(test::rng())));
}

Eigen::Vector4d wxyz(const Quaternion& q) {
  return {q.w(), q.x(), q.y(), q.z()};
}

TEST(Quaternion, HamiltonBasisProducts) {
  const Quaternion i(0, 1, 0, 0), j(0, 0, 1, 0), k(0, 0, 0, 1), minus_one(-1, 0, 0, 0);
  EXPECT_EQ(wxyz(quat_multiply(i, j)), wxyz(k));
  EXPECT_EQ(wxyz(quat_multiply(j, k)), wxyz(i));
  EXPECT_EQ(wxyz(quat_multiply(k, i)), wxyz(j));
  EXPECT_EQ(wxyz(quat_multiply(j, i)), -wxyz(k));
  EXPECT_EQ(wxyz(quat_multiply(i, i)), wxyz(minus_one));
  EXPECT_EQ(wxyz(quat_multiply(quat_multiply(i, j), k)), wxyz(minus_one));  // ijk = −1
}

TEST(Quaternion, ScalarVectorProductAgreesWithEigen) {
  for (int n = 0; n < 1000; ++n) {
    const Quaternion a(test::uniform(-2, 2), test::uniform(-2, 2), test::uniform(-2, 2),
                       test::uniform(-2, 2));
    const Quaternion b(test::uniform(-2, 2), test::uniform(-2, 2), test::uniform(-2, 2),
                       test::uniform(-2, 2));
    EXPECT_TRUE(test::near(wxyz(quat_multiply(a, b)), wxyz(a * b), 1e-14));
  }
}

TEST(Quaternion, LectureWorkedExampleQyTimesQx) {
  // 90° about y after 90° about x: q_y·q_x = ½(1 + i + j − k), a rotation by γ = 120° about
  // n̂ = (1, 1, −1)/√3.
  const Quaternion qx = quat_from_axis_angle(Eigen::Vector3d::UnitX(), kHalfPi);
  const Quaternion qy = quat_from_axis_angle(Eigen::Vector3d::UnitY(), kHalfPi);
  const Quaternion q = quat_multiply(qy, qx);
  EXPECT_TRUE(test::near(wxyz(q), Eigen::Vector4d(0.5, 0.5, 0.5, -0.5), 1e-15));
  const AxisAngle aa = axis_angle_from_quat(q);
  EXPECT_NEAR(rad_to_deg(aa.angle_rad), 120.0, 1e-12);
  EXPECT_TRUE(test::near(aa.axis, Eigen::Vector3d(1, 1, -1) / std::sqrt(3.0), 1e-15));
  // And it is the same rotation as the matrices' product.
  EXPECT_TRUE(test::near(matrix_from_quat(q), rot_y(kHalfPi) * rot_x(kHalfPi), 1e-15));
}

TEST(Quaternion, ConjugateNormInverse) {
  const Quaternion q(1, 2, -3, 4);
  EXPECT_EQ(wxyz(quat_conjugate(q)), Eigen::Vector4d(1, -2, 3, -4));
  EXPECT_DOUBLE_EQ(quat_norm(q), std::sqrt(30.0));
  EXPECT_TRUE(
      test::near(wxyz(quat_multiply(q, quat_inverse(q))), Eigen::Vector4d(1, 0, 0, 0), 1e-15));
  EXPECT_TRUE(
      test::near(wxyz(quat_multiply(quat_inverse(q), q)), Eigen::Vector4d(1, 0, 0, 0), 1e-15));
  EXPECT_NEAR(quat_norm(quat_normalized(q)), 1.0, 1e-15);
  EXPECT_THROW(quat_inverse(Quaternion(0, 0, 0, 0)), std::invalid_argument);
  EXPECT_THROW(quat_normalized(Quaternion(0, 0, 0, 0)), std::invalid_argument);
}

TEST(Quaternion, RotatingAPointEqualsTheMatrix) {
  for (int n = 0; n < 1000; ++n) {
    const Quaternion q = random_quat();
    const Eigen::Vector3d p(test::uniform(-100, 100), test::uniform(-100, 100),
                            test::uniform(-100, 100));
    EXPECT_TRUE(test::near(quat_rotate(q, p), matrix_from_quat(q) * p, 1e-12));
    EXPECT_TRUE(test::near(quat_rotate(q, p), q.toRotationMatrix() * p, 1e-12));
  }
}

TEST(Quaternion, ConcatenationIsMatrixProduct) {
  for (int n = 0; n < 500; ++n) {
    const Quaternion a = random_quat(), b = random_quat();
    EXPECT_TRUE(test::near(matrix_from_quat(quat_multiply(a, b)),
                           matrix_from_quat(a) * matrix_from_quat(b), 1e-14));
  }
}

TEST(Quaternion, MatrixFormulaMatchesRodrigues) {
  for (int n = 0; n < 500; ++n) {
    const Eigen::Vector3d axis = test::random_unit();
    const double angle = test::uniform(-kPi, kPi);
    EXPECT_TRUE(test::near(matrix_from_quat(quat_from_axis_angle(axis, angle)),
                           rodrigues(axis, angle), 1e-15));
  }
}

TEST(Quaternion, FromMatrixRoundTripsAndBothMethodsAgree) {
  for (int n = 0; n < 2000; ++n) {
    const Quaternion q = quat_canonical(random_quat());
    const Eigen::Matrix3d R = matrix_from_quat(q);
    EXPECT_TRUE(test::near(wxyz(quat_from_matrix(R)), wxyz(q), 1e-14));
    EXPECT_TRUE(test::near(wxyz(quat_from_matrix_diagonal(R)), wxyz(q), 1e-7));
  }
}

TEST(Quaternion, FromMatrixIsRobustNearHalfTurns) {
  // At 180° w → 0: the largest-diagonal method never divides by the small w.
  for (int n = 0; n < 500; ++n) {
    const Eigen::Vector3d axis = test::random_unit();
    for (double a : {kPi, kPi - 1e-9, kPi - 1e-13}) {
      const Eigen::Matrix3d R = rodrigues(axis, a);
      const Quaternion q = quat_from_matrix(R);
      EXPECT_NEAR(quat_norm(q), 1.0, 1e-15);
      EXPECT_TRUE(test::near(matrix_from_quat(q), R, 2e-15));
      EXPECT_TRUE(test::near(matrix_from_quat(quat_from_matrix_diagonal(R)), R, 1e-7));
    }
  }
}

TEST(Quaternion, DoubleCoverAndCanonicalSign) {
  const Quaternion q = random_quat();
  const Quaternion minus_q(-q.w(), -q.x(), -q.y(), -q.z());
  EXPECT_TRUE(quat_same_rotation(q, minus_q));
  EXPECT_TRUE(test::near(matrix_from_quat(q), matrix_from_quat(minus_q), 1e-15));
  EXPECT_FALSE(quat_same_rotation(
      q, quat_multiply(q, quat_from_axis_angle(Eigen::Vector3d::UnitX(), 0.01))));
  EXPECT_GT(quat_canonical(minus_q).w(), 0);
  EXPECT_EQ(wxyz(quat_canonical(Quaternion(0, -1, 2, 0))), Eigen::Vector4d(0, 1, -2, 0));
  EXPECT_EQ(wxyz(quat_canonical(Quaternion(0, 0, -1, 0))), Eigen::Vector4d(0, 0, 1, 0));
  EXPECT_EQ(wxyz(quat_canonical(Quaternion(0, 0, 0, -1))), Eigen::Vector4d(0, 0, 0, 1));
  EXPECT_EQ(wxyz(quat_canonical(Quaternion(-0.0, 0, 3, 4))), Eigen::Vector4d(0, 0, 3, 4));
  // The matrix route always gives the canonical one.
  EXPECT_GE(quat_from_matrix(rodrigues(Eigen::Vector3d(0, -1, 0), kPi)).y(), 0);
}

TEST(Quaternion, AxisAngleRoundTrip) {
  for (int n = 0; n < 1000; ++n) {
    const Eigen::Vector3d axis = test::random_unit();
    const double angle = test::uniform(0, kPi);
    const AxisAngle back = axis_angle_from_quat(quat_from_axis_angle(axis, angle));
    EXPECT_NEAR(back.angle_rad, angle, 1e-14);
    EXPECT_TRUE(test::near(back.axis, axis, 1e-9));
  }
  const AxisAngle zero = axis_angle_from_quat(Quaternion::Identity());
  EXPECT_EQ(zero.angle_rad, 0.0);
  EXPECT_EQ(zero.axis, Eigen::Vector3d::UnitZ());
}

TEST(Quaternion, SlerpEndpointsMidpointAndShorterArc) {
  const Quaternion q0 = quat_from_axis_angle(Eigen::Vector3d::UnitZ(), 0.2);
  const Quaternion q1 = quat_from_axis_angle(Eigen::Vector3d::UnitZ(), 1.4);
  EXPECT_TRUE(test::near(wxyz(quat_slerp(q0, q1, 0)), wxyz(q0), 1e-15));
  EXPECT_TRUE(test::near(wxyz(quat_slerp(q0, q1, 1)), wxyz(q1), 1e-15));
  EXPECT_TRUE(test::near(wxyz(quat_slerp(q0, q1, 0.5)),
                         wxyz(quat_from_axis_angle(Eigen::Vector3d::UnitZ(), 0.8)), 1e-15));
  // Constant angular velocity: a quarter of the way is a quarter of the angle.
  EXPECT_TRUE(test::near(wxyz(quat_slerp(q0, q1, 0.25)),
                         wxyz(quat_from_axis_angle(Eigen::Vector3d::UnitZ(), 0.5)), 1e-15));
  // −q1 is the same rotation; slerp still takes the short way and gives the same path.
  const Quaternion minus_q1(-q1.w(), -q1.x(), -q1.y(), -q1.z());
  EXPECT_TRUE(quat_same_rotation(quat_slerp(q0, minus_q1, 0.5), quat_slerp(q0, q1, 0.5)));
  // From 170° to −170° about z the short way crosses 180°, not 0°.
  const Quaternion a = quat_from_axis_angle(Eigen::Vector3d::UnitZ(), deg_to_rad(170));
  const Quaternion b = quat_from_axis_angle(Eigen::Vector3d::UnitZ(), deg_to_rad(-170));
  EXPECT_NEAR(rad_to_deg(axis_angle_from_quat(quat_slerp(a, b, 0.5)).angle_rad), 180.0, 1e-9);
}

TEST(Quaternion, SlerpFallsBackToNlerpForNearlyParallelInputs) {
  const Quaternion q0 = quat_from_axis_angle(Eigen::Vector3d::UnitX(), 0.3);
  const Quaternion q1 = quat_from_axis_angle(Eigen::Vector3d::UnitX(), 0.3 + 1e-12);
  const Quaternion mid = quat_slerp(q0, q1, 0.5);
  EXPECT_TRUE(mid.coeffs().allFinite());
  EXPECT_NEAR(quat_norm(mid), 1.0, 1e-15);
  EXPECT_TRUE(quat_same_rotation(mid, q0, 1e-20 + 1e-15));
  EXPECT_TRUE(quat_slerp(q0, q0, 0.7).coeffs().allFinite());
}

}  // namespace
}  // namespace toolpose::kinematics
