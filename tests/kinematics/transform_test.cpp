#include "toolpose/kinematics/transform.hpp"

#include <gtest/gtest.h>

#include "support/test_support.hpp"
#include "toolpose/kinematics/axis_angle.hpp"

namespace toolpose::kinematics {
namespace {

Transform random_transform() {
  return {rodrigues(test::random_unit(), test::uniform(-3, 3)),
          Eigen::Vector3d(test::uniform(-500, 500), test::uniform(-500, 500),
                          test::uniform(-500, 500))};
}

TEST(Transform, ComposeMatchesHomogeneousMatrices) {
  for (int i = 0; i < 200; ++i) {
    const Transform a = random_transform(), b = random_transform();
    EXPECT_TRUE(test::near((a * b).matrix(), a.matrix() * b.matrix(), 1e-12));
  }
}

TEST(Transform, InverseUndoes) {
  for (int i = 0; i < 200; ++i) {
    const Transform T = random_transform();
    EXPECT_TRUE((T * T.inverse()).is_approx(Transform::identity(), 1e-12));
    EXPECT_TRUE((T.inverse() * T).is_approx(Transform::identity(), 1e-12));
  }
}

TEST(Transform, PointsMoveVectorsOnlyTurn) {
  const Transform T{rodrigues(Eigen::Vector3d::UnitZ(), std::acos(-1.0) / 2), {10, 0, 0}};
  EXPECT_TRUE(test::near(T.apply_point({1, 0, 0}), Eigen::Vector3d(10, 1, 0), 1e-15));
  EXPECT_TRUE(test::near(T.apply_vector({1, 0, 0}), Eigen::Vector3d(0, 1, 0), 1e-15));
  const Eigen::Vector4d h = T.matrix() * Eigen::Vector4d(1, 0, 0, 1);
  EXPECT_TRUE(test::near(h.head<3>(), T.apply_point({1, 0, 0}), 1e-15));
  EXPECT_TRUE(test::near(T.inverse().apply_point(T.apply_point({3, -4, 5})),
                         Eigen::Vector3d(3, -4, 5), 1e-14));
}

TEST(Transform, FramesChain) {
  // T_a_c = T_a_b · T_b_c: a point given in c reaches a through b.
  const Transform T_a_b = random_transform(), T_b_c = random_transform();
  const Eigen::Vector3d p_c(1, 2, 3);
  EXPECT_TRUE(test::near((T_a_b * T_b_c).apply_point(p_c),
                         T_a_b.apply_point(T_b_c.apply_point(p_c)), 1e-12));
}

}  // namespace
}  // namespace toolpose::kinematics
