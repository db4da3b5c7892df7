#include "toolpose/kinematics/euler.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "support/test_support.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/quaternion.hpp"
#include "toolpose/kinematics/rotation.hpp"

namespace toolpose::kinematics {
namespace {

constexpr EulerOrder kAll[] = {EulerOrder::XYZ, EulerOrder::XZY, EulerOrder::YXZ, EulerOrder::YZX,
                               EulerOrder::ZXY, EulerOrder::ZYX, EulerOrder::XYX, EulerOrder::XZX,
                               EulerOrder::YXY, EulerOrder::YZY, EulerOrder::ZXZ, EulerOrder::ZYZ};

Eigen::Matrix3d random_rotation() {
  std::normal_distribution<> n;
  Quaternion q(n(test::rng()), n(test::rng()), n(test::rng()), n(test::rng()));
  return matrix_from_quat(quat_normalized(q));
}

void expect_in_range(EulerOrder order, const Eigen::Vector3d& a) {
  EXPECT_GE(a[0], -kPi);
  EXPECT_LE(a[0], kPi);
  EXPECT_GE(a[2], -kPi);
  EXPECT_LE(a[2], kPi);
  if (is_proper_euler(order)) {
    EXPECT_GE(a[1], 0.0);
    EXPECT_LE(a[1], kPi);
  } else {
    EXPECT_GE(a[1], -kHalfPi);
    EXPECT_LE(a[1], kHalfPi);
  }
}

TEST(Euler, NamesAndParsing) {
  EXPECT_EQ(parse_euler_order("ZYX"), EulerOrder::ZYX);
  EXPECT_EQ(parse_euler_order("zyx"), EulerOrder::ZYX);
  EXPECT_EQ(parse_euler_order("313"), EulerOrder::ZXZ);
  EXPECT_EQ(parse_euler_order("123"), EulerOrder::XYZ);
  EXPECT_FALSE(parse_euler_order("ZZY"));
  EXPECT_FALSE(parse_euler_order("XY"));
  for (EulerOrder o : kAll) EXPECT_EQ(parse_euler_order(to_string(o)), o);
  EXPECT_TRUE(is_proper_euler(EulerOrder::ZXZ));
  EXPECT_FALSE(is_proper_euler(EulerOrder::ZYX));
}

TEST(Euler, MatrixIsTheProductOfElementaryRotations) {
  const Eigen::Vector3d a(0.3, -0.7, 1.1);
  EXPECT_TRUE(test::near(euler_to_matrix(EulerOrder::ZYX, a),
                         rot_z(a[0]) * rot_y(a[1]) * rot_x(a[2]), 1e-16));
  EXPECT_TRUE(test::near(euler_to_matrix(EulerOrder::XYZ, a),
                         rot_x(a[0]) * rot_y(a[1]) * rot_z(a[2]), 1e-16));
  EXPECT_TRUE(test::near(euler_to_matrix(EulerOrder::ZXZ, a),
                         rot_z(a[0]) * rot_x(a[1]) * rot_z(a[2]), 1e-16));
  EXPECT_TRUE(
      test::near(rpy_to_matrix(a[2], a[1], a[0]), euler_to_matrix(EulerOrder::ZYX, a), 1e-16));
}

// The lecture's 123 convention, written with frame (passive) matrices and expanded by hand:
// M(φ, θ, ψ) = R3(ψ)·R2(θ)·R1(φ) with passive R_k. It is the transpose of our active XYZ matrix.
TEST(Euler, LectureExpanded123MatrixIsTheTransposeOfActiveXYZ) {
  const double phi = 0.4, theta = -0.9, psi = 2.2;
  const double cf = std::cos(phi), sf = std::sin(phi), ct = std::cos(theta), st = std::sin(theta),
               cp = std::cos(psi), sp = std::sin(psi);
  Eigen::Matrix3d M;
  M << ct * cp, cf * sp + sf * st * cp, sf * sp - cf * st * cp,  //
      -ct * sp, cf * cp - sf * st * sp, sf * cp + cf * st * sp,  //
      st, -sf * ct, cf * ct;
  const Eigen::Matrix3d R = euler_to_matrix(EulerOrder::XYZ, {phi, theta, psi});
  EXPECT_TRUE(test::near(M, R.transpose(), 1e-15));
  // So the lecture's angles come back from our extraction of Mᵀ.
  EXPECT_TRUE(test::near(matrix_to_euler(EulerOrder::XYZ, M.transpose()),
                         Eigen::Vector3d(phi, theta, psi), 1e-14));
}

TEST(Euler, ContractExampleInGimbalLock) {
  // docs/interface.md's example: rotation [[0, 1, 0], [0, 0, 1], [1, 0, 0]] is ZYX [−90, −90, 0].
  Eigen::Matrix3d R;
  R << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  const Eigen::Vector3d a = matrix_to_euler(EulerOrder::ZYX, R);
  EXPECT_EQ(rad_to_deg(a[0]), -90.0);
  EXPECT_EQ(rad_to_deg(a[1]), -90.0);
  EXPECT_EQ(a[2], 0.0);
}

TEST(Euler, RandomRoundTripsInAllOrders) {
  for (EulerOrder order : kAll) {
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Matrix3d R = random_rotation();
      const Eigen::Vector3d a = matrix_to_euler(order, R);
      expect_in_range(order, a);
      ASSERT_TRUE(test::near(euler_to_matrix(order, a), R, 1e-13)) << to_string(order);
    }
  }
}

TEST(Euler, AnglesInsideTheRangeComeBackUnchanged) {
  for (EulerOrder order : kAll) {
    for (int i = 0; i < 2000; ++i) {
      Eigen::Vector3d a(test::uniform(-3.1, 3.1), test::uniform(-1.5, 1.5),
                        test::uniform(-3.1, 3.1));
      if (is_proper_euler(order)) a[1] = test::uniform(0.05, 3.1);
      const Eigen::Vector3d back = matrix_to_euler(order, euler_to_matrix(order, a));
      ASSERT_TRUE(test::near(back, a, 1e-12)) << to_string(order);
    }
  }
}

TEST(Euler, GimbalLockPutsEverythingIntoTheFirstAngle) {
  for (EulerOrder order : kAll) {
    const double locks[] = {is_proper_euler(order) ? 0.0 : kHalfPi,
                            is_proper_euler(order) ? kPi : -kHalfPi};
    for (double lock : locks) {
      for (int i = 0; i < 200; ++i) {
        const Eigen::Vector3d a(test::uniform(-3, 3), lock, test::uniform(-3, 3));
        const Eigen::Matrix3d R = euler_to_matrix(order, a);
        const Eigen::Vector3d back = matrix_to_euler(order, R);
        EXPECT_EQ(back[2], 0.0) << to_string(order);
        EXPECT_EQ(back[1], lock) << to_string(order);
        expect_in_range(order, back);
        ASSERT_TRUE(test::near(euler_to_matrix(order, back), R, 1e-14)) << to_string(order);
      }
    }
  }
}

TEST(Euler, AccurateRightUpToTheSingularity) {
  // Day's method solves a3 against the a1 it chose, so the matrix is rebuilt to rounding even
  // 1e-10 rad from gimbal lock, where the split between a1 and a3 is ill-conditioned.
  for (EulerOrder order : kAll) {
    const double lock = is_proper_euler(order) ? 0.0 : kHalfPi;
    for (double eps : {1e-4, 1e-8, 1e-10, 1e-13}) {
      const Eigen::Vector3d a(0.8, lock - eps * (is_proper_euler(order) ? -1 : 1), -2.1);
      const Eigen::Matrix3d R = euler_to_matrix(order, a);
      const Eigen::Vector3d back = matrix_to_euler(order, R);
      EXPECT_TRUE(test::near(euler_to_matrix(order, back), R, 2e-15)) << to_string(order) << eps;
    }
  }
}

TEST(Euler, NoJumpNearTheIdentity) {
  // Eigen's eulerAngles puts its first angle in [0, π], so a tiny negative yaw comes out near π.
  const Eigen::Vector3d tiny(-1e-6, 2e-6, -3e-6);
  EXPECT_TRUE(test::near(matrix_to_euler(EulerOrder::ZYX, euler_to_matrix(EulerOrder::ZYX, tiny)),
                         tiny, 1e-15));
  EXPECT_TRUE(test::near(matrix_to_euler(EulerOrder::XYZ, Eigen::Matrix3d::Identity()),
                         Eigen::Vector3d::Zero(), 0));
}

}  // namespace
}  // namespace toolpose::kinematics
