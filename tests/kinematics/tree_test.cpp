#include "toolpose/kinematics/tree.hpp"
#include <cmath>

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
  EXPECT_TRUE(
      relative_pose(s, 4, 1).is_approx((T_base_spindle.inverse() * T_base_tool).inverse(), 1e-13));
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
  expect_tree_error(
      j, 4, "parent",
      "two root frames, 'base' and 'table': every frame but one must be some joint's child");

  j = mill_turn();
  j.push_back(spec("loop1", "a", "b", JointType::fixed));
  j.push_back(spec("loop2", "b", "a", JointType::fixed));
  expect_tree_error(j, 4, "parent",
                    "joint 'loop1' is part of a cycle not connected to root 'base'");

  expect_tree_error({spec("a", "p", "q", JointType::fixed), spec("b", "q", "p", JointType::fixed)},
                    0, "parent", "no root frame: the joints form a cycle");
  expect_tree_error({spec("self", "p", "p", JointType::fixed)}, 0, "child",
                    "frame 'p' is its own parent");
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
  // left origin (5, 0, 0) in root; right origin (0, 10, 0) turned 90°: in right's frame (−10, −5,
  // 0).
  EXPECT_TRUE(test::near(T_right_left.p, Eigen::Vector3d(-10, -5, 0), 1e-14));
}

// A tree with every joint type, axes both coordinate and oblique, origins that rotate and
// translate, classic DH tips, and two branches.
std::vector<JointSpec> every_joint_type() {
  const Transform rotated{rot_x(0.3) * rot_z(-1.1), {1, -2, 3}};
  const Transform shifted = Transform::translation({0, 0, 25});
  const Eigen::Vector3d oblique = Eigen::Vector3d(1, 2, -0.5).normalized();
  std::vector<JointSpec> j = {
      spec("C", "base", "spindle", JointType::continuous, Eigen::Vector3d::UnitZ()),
      spec("B", "spindle", "trunnion", JointType::revolute, -Eigen::Vector3d::UnitY(), rotated),
      spec("X", "base", "x_slide", JointType::prismatic, Eigen::Vector3d::UnitX(), shifted),
      spec("W", "x_slide", "w_slide", JointType::prismatic, oblique, rotated),
      spec("R", "w_slide", "head", JointType::revolute, oblique),
      spec("S", "head", "screw", JointType::screw, Eigen::Vector3d::UnitZ(), shifted),
      spec("Z", "screw", "cyl", JointType::cylindrical, Eigen::Vector3d::UnitX(), rotated),
      spec("P", "cyl", "plane", JointType::planar, oblique),
      spec("Q", "plane", "ball", JointType::spherical, Eigen::Vector3d::UnitZ(), rotated),
      spec("F", "spindle", "float", JointType::floating, Eigen::Vector3d::UnitZ(), shifted),
      spec("mount", "ball", "tool", JointType::fixed, Eigen::Vector3d::UnitX(),
           Transform::rotation(rot_y(-kHalfPi))),
      spec("mount2", "tool", "tip", JointType::fixed, Eigen::Vector3d::UnitX(), rotated),
  };
  j[5].joint.pitch_mm_per_rad = 2.5;
  // A classic DH joint: Rot_z(q) then the constant DH part.
  j.push_back(spec("D", "float", "dh_link", JointType::revolute, Eigen::Vector3d::UnitZ()));
  j.back().joint.tip = Transform{rot_x(0.7), {12, 0, 3}};
  j.back().joint.has_tip = true;
  return j;
}

TEST(RelativePath, EqualsTheWholeTreeForEveryPairOfFrames) {
  const Model m = Model::build(every_joint_type());
  State s(m);
  std::vector<double> q(m.value_count());
  for (int trial = 0; trial < 50; ++trial) {
    for (double& v : q) v = test::uniform(-3, 3);
    forward_kinematics(m, q, s);
    for (int a = 0; a < m.frame_count(); ++a) {
      for (int b = 0; b < m.frame_count(); ++b) {
        const RelativePath path(m, a, b);
        ASSERT_TRUE(path.evaluate(q).is_approx(relative_pose(s, a, b), 1e-12))
            << m.frame_name(a) << " -> " << m.frame_name(b);
      }
    }
  }
}

TEST(RelativePath, TheDefaultMachineIsOneRotationTwoTranslationsAndAPermutation) {
  const Model m = Model::build(mill_turn());
  const RelativePath path(m, *m.find_frame("spindle"), *m.find_frame("tool"));
  using Kind = FkFactor::Kind;
  const auto f = path.factors();
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f[0].kind, Kind::rotate);  // Rot_z(−C): the spindle joint inverted
  EXPECT_EQ(f[0].axis, 2);
  EXPECT_EQ(f[0].sign, -1);
  EXPECT_EQ(f[1].kind, Kind::translate);
  EXPECT_EQ(f[2].kind, Kind::translate);
  EXPECT_EQ(f[3].kind, Kind::constant);
  EXPECT_TRUE(f[3].permutes);  // the tool mount turns by −90° about y
  EXPECT_FALSE(f[3].translates);
  // Exact at quarter turns, as the interface promises: C = 90°, X = 40, Y = 5.
  const Transform T = path.evaluate(std::vector<double>{kHalfPi, 40, 5});
  const Transform expected{rot_z(-kHalfPi) * rot_y(-kHalfPi),
                           rot_z(-kHalfPi) * Eigen::Vector3d(40, 5, 0)};
  EXPECT_EQ(T.R, expected.R);
  EXPECT_EQ(T.p, expected.p);
  EXPECT_EQ(T.p, Eigen::Vector3d(5, -40, 0));
}

TEST(RelativePath, SameFrameIsTheIdentityAndBadFramesAreRefused) {
  const Model m = Model::build(mill_turn());
  const RelativePath self(m, 3, 3);
  EXPECT_TRUE(self.factors().empty());
  EXPECT_EQ(self.evaluate(std::vector<double>{1, 2, 3}).R, Eigen::Matrix3d::Identity());
  EXPECT_THROW(RelativePath(m, 0, 5), std::out_of_range);
  EXPECT_THROW(RelativePath(m, -1, 0), std::out_of_range);
}

TEST(RelativePath, EvaluatingDoesNotAllocate) {
  const Model m = Model::build(every_joint_type());
  const RelativePath path(m, *m.find_frame("tip"), *m.find_frame("dh_link"));
  std::vector<double> q(m.value_count(), 0.25);
  const long before = test::allocations();
  double sum = 0;
  for (int i = 0; i < 1000; ++i) {
    q[0] = i * 0.01;
    sum += path.evaluate(q).p.x();
  }
  EXPECT_EQ(test::allocations() - before, 0);
  EXPECT_TRUE(std::isfinite(sum));
}

// The Jacobian by central differences of forward kinematics: linear rows from the origin's
// motion, angular rows from vee(Ṙ·Rᵀ).
Eigen::Matrix<double, 6, Eigen::Dynamic> numeric_jacobian(const RelativePath& path,
                                                          std::vector<double> q) {
  const double h = 1e-6;
  const Eigen::Matrix3d R = path.evaluate(q).R;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, q.size());
  for (std::size_t k = 0; k < q.size(); ++k) {
    const double q0 = q[k];
    q[k] = q0 + h;
    const Transform plus = path.evaluate(q);
    q[k] = q0 - h;
    const Transform minus = path.evaluate(q);
    q[k] = q0;
    J.col(k).head<3>() = (plus.p - minus.p) / (2 * h);
    const Eigen::Matrix3d W = (plus.R - minus.R) / (2 * h) * R.transpose();
    J.col(k).tail<3>() =
        Eigen::Vector3d(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1)) / 2;
  }
  return J;
}

TEST(Jacobian, AgreesWithCentralDifferencesForEveryPairOfFramesAndEveryJointType) {
  const Model m = Model::build(every_joint_type());
  std::vector<double> q(m.value_count());
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;
  for (int trial = 0; trial < 20; ++trial) {
    for (double& v : q) v = test::uniform(-2, 2);
    for (int a = 0; a < m.frame_count(); ++a) {
      for (int b = 0; b < m.frame_count(); ++b) {
        const RelativePath path(m, a, b);
        const Transform T = path.jacobian(q, J);
        ASSERT_TRUE(T.is_approx(path.evaluate(q), 1e-12));
        const auto numeric = numeric_jacobian(path, q);
        const double scale = std::max(1.0, numeric.cwiseAbs().maxCoeff());
        ASSERT_LT((J - numeric).cwiseAbs().maxCoeff(), 1e-6 * scale)
            << m.frame_name(a) << " -> " << m.frame_name(b) << "\nanalytic\n"
            << J << "\nnumeric\n"
            << numeric;
      }
    }
  }
}

// A random tree: each joint hangs off a random earlier frame, with a random type (every type),
// axis (coordinate or oblique) and origin.
std::vector<JointSpec> random_tree(int joints) {
  using T = JointType;
  const T types[] = {T::fixed,       T::revolute, T::continuous, T::prismatic, T::screw,
                     T::cylindrical, T::planar,   T::spherical,  T::floating};
  std::vector<JointSpec> j;
  for (int i = 0; i < joints; ++i) {
    const int parent = static_cast<int>(test::uniform(0, i + 1 - 1e-9));
    const T type = types[static_cast<int>(test::uniform(0, 9 - 1e-9))];
    const Eigen::Vector3d axis =
        test::uniform(0, 1) < 0.5
            ? Eigen::Vector3d::Unit(static_cast<int>(test::uniform(0, 3 - 1e-9)))
            : test::random_unit();
    const Transform origin{
        rot_z(test::uniform(-3, 3)) * rot_x(test::uniform(-3, 3)),
        Eigen::Vector3d(test::uniform(-50, 50), test::uniform(-50, 50), test::uniform(-50, 50))};
    j.push_back(spec("J" + std::to_string(i), "f" + std::to_string(parent),
                     "f" + std::to_string(i + 1), type, axis, origin));
    if (type == T::screw) j.back().joint.pitch_mm_per_rad = test::uniform(-5, 5);
  }
  return j;
}

TEST(Jacobian, AgreesWithCentralDifferencesOnRandomTrees) {
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;
  for (int tree = 0; tree < 40; ++tree) {
    const Model m = Model::build(random_tree(2 + tree % 9));
    std::vector<double> q(m.value_count());
    for (double& v : q) v = test::uniform(-2, 2);
    for (int pair = 0; pair < 6; ++pair) {
      const int a = static_cast<int>(test::uniform(0, m.frame_count() - 1e-9));
      const int b = static_cast<int>(test::uniform(0, m.frame_count() - 1e-9));
      const RelativePath path(m, a, b);
      path.jacobian(q, J);
      ASSERT_EQ(J.cols(), m.value_count());
      if (m.value_count() == 0) continue;  // only fixed joints: nothing moves
      const auto numeric = numeric_jacobian(path, q);
      const double scale = std::max(1.0, numeric.cwiseAbs().maxCoeff());
      ASSERT_LT((J - numeric).cwiseAbs().maxCoeff(), 1e-6 * scale)
          << "tree " << tree << ": " << m.frame_name(a) << " -> " << m.frame_name(b);
    }
  }
}

TEST(Jacobian, VelocityIsTheJacobianTimesTheRatesAndDoesNotAllocate) {
  const Model m = Model::build(every_joint_type());
  const RelativePath path(m, *m.find_frame("tip"), *m.find_frame("dh_link"));
  std::vector<double> q(m.value_count()), rate(m.value_count());
  for (double& v : q) v = test::uniform(-2, 2);
  for (double& v : rate) v = test::uniform(-5, 5);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;
  path.jacobian(q, J);
  const Eigen::VectorXd expected = J * Eigen::Map<const Eigen::VectorXd>(rate.data(), rate.size());
  Twist twist;
  const long before = test::allocations();
  path.velocity(q, rate, twist);
  path.jacobian(q, J);
  EXPECT_EQ(test::allocations() - before, 0);
  EXPECT_TRUE(test::near(twist.linear, Eigen::Vector3d(expected.head<3>()), 1e-9));
  EXPECT_TRUE(test::near(twist.angular, Eigen::Vector3d(expected.tail<3>()), 1e-9));
}

TEST(Jacobian, TheDefaultMachineTurningIsTheFeedOfTheSpindle) {
  // Tool at X = 30 relative to the spindle turning at ω = 1 rad/s: the tool moves at 30 mm/s
  // tangentially (−ω × p in the spindle frame, which turns under it) and spins at −ω about z.
  const Model m = Model::build(mill_turn());
  const RelativePath path(m, *m.find_frame("spindle"), *m.find_frame("tool"));
  Twist t;
  path.velocity(std::vector<double>{0, 30, 0}, std::vector<double>{1, 0, 0}, t);
  EXPECT_TRUE(test::near(t.linear, Eigen::Vector3d(0, -30, 0), 1e-12));
  EXPECT_TRUE(test::near(t.angular, Eigen::Vector3d(0, 0, -1), 1e-12));
  path.velocity(std::vector<double>{0, 30, 0}, std::vector<double>{0, 2, 3}, t);
  EXPECT_TRUE(test::near(t.linear, Eigen::Vector3d(2, 3, 0), 1e-12));
  EXPECT_EQ(t.angular, Eigen::Vector3d::Zero());
}

TEST(Factor, ConstantsAreClassifiedAndInvertedAndFolded) {
  const FkFactor perm = constant_factor(Transform::rotation(rot_y(-kHalfPi) * rot_x(kPi)));
  EXPECT_TRUE(perm.rotates);
  EXPECT_TRUE(perm.permutes);
  EXPECT_FALSE(perm.translates);
  const FkFactor general = constant_factor(Transform{rot_z(0.3), {1, 0, 0}});
  EXPECT_TRUE(general.rotates);
  EXPECT_FALSE(general.permutes);
  EXPECT_TRUE(general.translates);
  // Multiplying by a signed permutation is exact and equals the full product.
  Transform T{rot_x(0.4) * rot_z(1.3), {1, 2, 3}};
  const Transform expected = T * perm.T;
  apply(perm, nullptr, T);
  EXPECT_EQ(T.R, expected.R);
  EXPECT_EQ(T.p, expected.p);
  // Inverse factors undo; neighbouring constants fold, and a constant times its inverse vanishes.
  const std::vector<FkFactor> pair = {general, inverse(general)};
  EXPECT_TRUE(fold_constants(pair).empty());
  FkFactor rotate;
  rotate.kind = FkFactor::Kind::rotate;
  rotate.axis = 0;
  const double q = 0.8;
  const std::vector<FkFactor> three = {general, rotate, inverse(rotate), perm};
  const std::vector<FkFactor> folded = fold_constants(three);
  EXPECT_EQ(folded.size(), 4u);  // the motions sit between the constants: nothing to fold
  const Transform P = product(folded, &q);
  EXPECT_TRUE(P.is_approx(general.T * perm.T, 1e-15));
}

}  // namespace
}  // namespace toolpose::kinematics
