#include "toolpose/kinematics/joint.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "support/test_support.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/axis_angle.hpp"
#include "toolpose/kinematics/quaternion.hpp"
#include "toolpose/kinematics/rotation.hpp"

namespace toolpose::kinematics {
namespace {

const Transform kOrigin{rot_x(0.3), {1, 2, 3}};

TEST(Joint, ValueCountsAndNames) {
  EXPECT_EQ(joint_value_count(JointType::fixed), 0);
  EXPECT_EQ(joint_value_count(JointType::revolute), 1);
  EXPECT_EQ(joint_value_count(JointType::continuous), 1);
  EXPECT_EQ(joint_value_count(JointType::prismatic), 1);
  EXPECT_EQ(joint_value_count(JointType::screw), 1);
  EXPECT_EQ(joint_value_count(JointType::cylindrical), 2);
  EXPECT_EQ(joint_value_count(JointType::planar), 3);
  EXPECT_EQ(joint_value_count(JointType::spherical), 4);
  EXPECT_EQ(joint_value_count(JointType::floating), 7);
  EXPECT_EQ(joint_value_names(JointType::planar)[2], "angle");
  EXPECT_TRUE(joint_value_is_angle(JointType::cylindrical, 0));
  EXPECT_FALSE(joint_value_is_angle(JointType::cylindrical, 1));
  EXPECT_EQ(to_string(JointType::spherical), "spherical");
}

TEST(Joint, MakeNormalisesAndRefusesZeroAxis) {
  const Joint j = make_joint(JointType::revolute, {}, {0, 0, 2});
  EXPECT_EQ(j.axis, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(j.coordinate_axis, 2);
  EXPECT_EQ(make_joint(JointType::revolute, {}, {0, -1, 0}).coordinate_sign, -1);
  EXPECT_EQ(make_joint(JointType::revolute, {}, {1, 1, 0}).coordinate_axis, -1);
  EXPECT_THROW(make_joint(JointType::revolute, {}, {0, 0, 0}), std::invalid_argument);
  EXPECT_THROW(make_joint(JointType::revolute, {}, {NAN, 0, 0}), std::invalid_argument);
}

TEST(Joint, FixedIsItsOrigin) {
  const Joint j = make_joint(JointType::fixed, kOrigin, {1, 0, 0});
  EXPECT_TRUE(joint_transform(j, nullptr).is_approx(kOrigin, 0));
}

TEST(Joint, RevoluteIsOriginThenRotation) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  const Joint j = make_joint(JointType::revolute, kOrigin, axis);
  const double q = 0.9;
  const Transform expected = kOrigin * Transform::rotation(rodrigues(axis, q));
  EXPECT_TRUE(joint_transform(j, &q).is_approx(expected, 1e-15));
  // About −z the rotation runs the other way.
  const Joint minus_z = make_joint(JointType::continuous, {}, {0, 0, -1});
  EXPECT_TRUE(test::near(joint_transform(minus_z, &q).R, rot_z(-q), 1e-16));
}

TEST(Joint, PrismaticTranslatesAlongTheAxis) {
  const Joint j = make_joint(JointType::prismatic, kOrigin, {0, 3, 4});
  const double q = 10;
  // The motion happens in the joint frame, i.e. along the origin-rotated axis in the parent.
  EXPECT_TRUE(test::near(joint_transform(j, &q).p, kOrigin.p + kOrigin.R * Eigen::Vector3d(0, 6, 8),
                         1e-14));
  EXPECT_TRUE(test::near(joint_transform(j, &q).R, kOrigin.R, 0));
}

TEST(Joint, ScrewAdvancesByPitchPerTurn) {
  const double pitch_per_turn = 5;  // mm per 360°
  const Joint j = make_joint(JointType::screw, {}, {0, 0, 1}, pitch_per_turn / (2 * kPi));
  const double full_turn = 2 * kPi, quarter = kHalfPi;
  EXPECT_TRUE(test::near(joint_transform(j, &full_turn).p, Eigen::Vector3d(0, 0, 5), 1e-14));
  EXPECT_TRUE(test::near(joint_transform(j, &full_turn).R, Eigen::Matrix3d::Identity(), 1e-15));
  EXPECT_TRUE(test::near(joint_transform(j, &quarter).p, Eigen::Vector3d(0, 0, 1.25), 1e-15));
  EXPECT_TRUE(test::near(joint_transform(j, &quarter).R, rot_z(quarter), 1e-15));
}

TEST(Joint, CylindricalTurnsAndSlides) {
  const Joint j = make_joint(JointType::cylindrical, {}, {1, 0, 0});
  const double q[] = {0.4, 7};
  const Transform T = joint_transform(j, q);
  EXPECT_TRUE(test::near(T.R, rot_x(0.4), 1e-16));
  EXPECT_TRUE(test::near(T.p, Eigen::Vector3d(7, 0, 0), 0));
}

TEST(Joint, PlanarMovesInThePlaneAndTurnsAboutItsNormal) {
  const Joint z = make_joint(JointType::planar, {}, {0, 0, 1});
  EXPECT_EQ(z.plane_u, Eigen::Vector3d::UnitX());
  EXPECT_EQ(z.plane_v, Eigen::Vector3d::UnitY());
  const double q[] = {3, -4, 0.25};
  const Transform T = joint_transform(z, q);
  EXPECT_TRUE(test::near(T.p, Eigen::Vector3d(3, -4, 0), 0));
  EXPECT_TRUE(test::near(T.R, rot_z(0.25), 1e-16));
  // Any normal: the in-plane basis is orthonormal and right-handed with the axis.
  const Joint g = make_joint(JointType::planar, {}, {1, 2, 3});
  EXPECT_NEAR(g.plane_u.dot(g.axis), 0, 1e-15);
  EXPECT_NEAR(g.plane_v.dot(g.axis), 0, 1e-15);
  EXPECT_TRUE(test::near(g.plane_u.cross(g.plane_v), g.axis, 1e-15));
  EXPECT_NEAR(joint_transform(g, q).p.dot(g.axis), 0, 1e-14);
}

TEST(Joint, SphericalIsTheNormalisedQuaternion) {
  const Joint j = make_joint(JointType::spherical, kOrigin, {1, 0, 0});
  const Quaternion q = quat_from_axis_angle(Eigen::Vector3d(1, 1, 0), 1.0);
  const double unnormalised[] = {2 * q.w(), 2 * q.x(), 2 * q.y(), 2 * q.z()};
  EXPECT_TRUE(
      joint_transform(j, unnormalised)
          .is_approx(kOrigin * Transform::rotation(rodrigues(Eigen::Vector3d(1, 1, 0), 1.0)),
                     1e-15));
}

TEST(Joint, FloatingTranslatesThenRotates) {
  const Joint j = make_joint(JointType::floating, {}, {1, 0, 0});
  const Quaternion q = quat_from_axis_angle(Eigen::Vector3d::UnitY(), 0.5);
  const double v[] = {1, 2, 3, q.w(), q.x(), q.y(), q.z()};
  const Transform T = joint_transform(j, v);
  EXPECT_TRUE(test::near(T.p, Eigen::Vector3d(1, 2, 3), 0));
  EXPECT_TRUE(test::near(T.R, rot_y(0.5), 1e-15));
}

TEST(Joint, TipComesAfterTheMotion) {
  Joint j = make_joint(JointType::revolute, {}, {0, 0, 1});
  j.tip = Transform::translation({100, 0, 0});
  j.has_tip = true;
  const double q = kHalfPi;
  EXPECT_TRUE(test::near(joint_transform(j, &q).p, Eigen::Vector3d(0, 100, 0), 1e-13));
}

}  // namespace
}  // namespace toolpose::kinematics
