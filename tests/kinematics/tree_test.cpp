#include "toolpose/kinematics/tree.hpp"

#include <gtest/gtest.h>

#include "support/test_support.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/rotation.hpp"

#include "support/count_allocations.hpp"

namespace toolpose::kinematics {
namespace {

JointSpec spec(std::string name, std::string parent, std::string child, JointType type,
               Eigen::Vector3d axis = Eigen::Vector3d::UnitX(), Transform origin = {}) {
  return {std::move(name), std::move(parent), std::move(child), make_joint(type, origin, axis)};
}

// The default mill-turn machine, joints deliberately out of order.
std::vector<JointSpec> mill_turn() {
  return {
      spec("Y", "x_slide", "y_slide", JointType::prismatic, Eigen::Vector3d::UnitY()),
      spec("C", "base", "spindle", JointType::continuous, Eigen::Vector3d::UnitZ()),
      spec("tool_mount", "y_slide", "tool", JointType::fixed, Eigen::Vector3d::UnitX(),
           Transform::rotation(rot_y(-kHalfPi))),
      spec("X", "base", "x_slide", JointType::prismatic, Eigen::Vector3d::UnitX()),
  };
}

TEST(Tree, FramesAreInDepthFirstOrderWithParentsFirst) {
  const Model m = Model::build(mill_turn());
  ASSERT_EQ(m.frame_count(), 5);
  EXPECT_EQ(m.frame_name(0), "base");
  EXPECT_EQ(m.parent(0), -1);
  for (int i = 1; i < m.frame_count(); ++i) EXPECT_LT(m.parent(i), i);
  EXPECT_EQ(m.value_count(), 3);
  // Depth-first, children in input order: spindle (C), then x_slide, y_slide, tool.
  EXPECT_EQ(m.frame_name(1), "spindle");
  EXPECT_EQ(m.frame_name(2), "x_slide");
  EXPECT_EQ(m.frame_name(3), "y_slide");
  EXPECT_EQ(m.frame_name(4), "tool");
  EXPECT_EQ(m.joint_name(3), "Y");
  EXPECT_EQ(*m.find_joint("X"), 2);
  EXPECT_EQ(*m.find_frame("tool"), 4);
  EXPECT_FALSE(m.find_frame("nope"));
}

TEST(Tree, ForwardKinematicsMatchesHandMultipliedChain) {
  const Model m = Model::build(mill_turn());
  State s(m);
  // q in frame order: C (rad), X, Y.
  const double C = 0.7, X = 40, Y = 5;
  const std::vector<double> q = {C, X, Y};
  forward_kinematics(m, q, s);
  const Transform T_base_tool{rot_y(-kHalfPi), {X, Y, 0}};
  EXPECT_TRUE(s.T_root_frame[4].is_approx(T_base_tool, 1e-14));
  const Transform T_base_spindle = Transform::rotation(rot_z(C));
  EXPECT_TRUE(s.T_root_frame[1].is_approx(T_base_spindle, 1e-15));
  // Tool relative to spindle = (⁰T_spindle)⁻¹ · ⁰T_tool.
  EXPECT_TRUE(relative_pose(s, 1, 4).is_approx(T_base_spindle.inverse() * T_base_tool, 1e-14));
  EXPECT_TRUE(relative_pose(s, 4, 1).is_approx((T_base_spindle.inverse() * T_base_tool).inverse(), 1e-13));
}

TEST(Tree, ForwardKinematicsDoesNotAllocate) {
  const Model m = Model::build(mill_turn());
  State s(m);
  std::vector<double> q = {0.1, 20, -3};
  const long before = test::allocations();
  for (int i = 0; i < 1000; ++i) {
    q[0] = i * 0.01;
    forward_kinematics(m, q, s);
    const Transform T = relative_pose(s, 1, 4);
    ASSERT_TRUE(T.p.allFinite());
  }
  EXPECT_EQ(test::allocations() - before, 0);
}

TEST(Tree, SizeMismatchIsRefused) {
  const Model m = Model::build(mill_turn());
  State s(m);
  const std::vector<double> short_q = {0.1};
  EXPECT_THROW(forward_kinematics(m, short_q, s), std::invalid_argument);
}

void expect_tree_error(const std::vector<JointSpec>& joints, int index, const std::string& field,
                       const std::string& message) {
  try {
    Model::build(joints);
    FAIL() << "expected TreeError: " << message;
  } catch (const TreeError& e) {
    EXPECT_EQ(e.joint_index(), index);
    EXPECT_EQ(e.field(), field);
    EXPECT_EQ(std::string(e.what()), message);
  }
}

TEST(Tree, InvalidTreesAreRefusedWithTheJointAtFault) {
  auto j = mill_turn();
  j.push_back(spec("X", "tool", "probe", JointType::fixed));
  expect_tree_error(j, 4, "name", "duplicate joint name 'X'");

  j = mill_turn();
  j.push_back(spec("Z", "base", "tool", JointType::prismatic));
  expect_tree_error(j, 4, "child", "frame 'tool' already has a parent joint 'tool_mount'");

  j = mill_turn();
  j.push_back(spec("B", "table", "probe", JointType::fixed));
  expect_tree_error(j, 4, "parent",
                    "two root frames, 'base' and 'table': every frame but one must be some joint's child");

  j = mill_turn();
  j.push_back(spec("loop1", "a", "b", JointType::fixed));
  j.push_back(spec("loop2", "b", "a", JointType::fixed));
  expect_tree_error(j, 4, "parent", "joint 'loop1' is part of a cycle not connected to root 'base'");

  expect_tree_error({spec("a", "p", "q", JointType::fixed), spec("b", "q", "p", JointType::fixed)}, 0,
                    "parent", "no root frame: the joints form a cycle");
  expect_tree_error({spec("self", "p", "p", JointType::fixed)}, 0, "child", "frame 'p' is its own parent");
  expect_tree_error({}, -1, "", "the tree has no joints");
}

TEST(Tree, BranchesShareTheirCommonParent) {
  // A two-branch tree: the pose between branch tips goes through their common root.
  const std::vector<JointSpec> joints = {
      spec("a", "root", "left", JointType::prismatic, Eigen::Vector3d::UnitX()),
      spec("b", "root", "right", JointType::revolute, Eigen::Vector3d::UnitZ(),
           Transform::translation({0, 10, 0})),
  };
  const Model m = Model::build(joints);
  State s(m);
  const std::vector<double> q = {5, kHalfPi};
  forward_kinematics(m, q, s);
  const Transform T_right_left = relative_pose(s, *m.find_frame("right"), *m.find_frame("left"));
  // left origin (5, 0, 0) in root; right origin (0, 10, 0) turned 90°: in right's frame (−10, −5, 0).
  EXPECT_TRUE(test::near(T_right_left.p, Eigen::Vector3d(-10, -5, 0), 1e-14));
}

}  // namespace
}  // namespace toolpose::kinematics
