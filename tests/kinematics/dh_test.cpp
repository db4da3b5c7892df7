#include "toolpose/kinematics/dh.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "support/test_support.hpp"
#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/rotation.hpp"

namespace toolpose::kinematics {
namespace {

Transform trans(double x, double y, double z) {
  return Transform::translation({x, y, z});
}

TEST(Dh, ClassicAndModifiedAreTheirProducts) {
  const DhParams p{0.3, 12, 40, -1.1};
  const Transform classic = Transform::rotation(rot_z(p.theta_rad)) * trans(0, 0, p.d_mm) *
                            trans(p.a_mm, 0, 0) * Transform::rotation(rot_x(p.alpha_rad));
  const Transform modified = Transform::rotation(rot_x(p.alpha_rad)) * trans(p.a_mm, 0, 0) *
                             Transform::rotation(rot_z(p.theta_rad)) * trans(0, 0, p.d_mm);
  EXPECT_TRUE(dh_transform(DhConvention::classic, p).is_approx(classic, 1e-14));
  EXPECT_TRUE(dh_transform(DhConvention::modified, p).is_approx(modified, 1e-14));
  // Written out: the classic matrix's last column is (a cos θ, a sin θ, d).
  const Transform T = dh_transform(DhConvention::classic, p);
  EXPECT_TRUE(test::near(T.p, Eigen::Vector3d(40 * std::cos(0.3), 40 * std::sin(0.3), 12), 1e-13));
  EXPECT_NEAR(T.R(2, 1), std::sin(-1.1), 1e-15);
  EXPECT_NEAR(T.R(2, 2), std::cos(-1.1), 1e-15);
}

// The axis lines of a chain: each frame's z axis, with the point slid along it by `slide`.
std::vector<AxisLine> axes_of(const std::vector<Transform>& frames, double slide) {
  std::vector<AxisLine> lines;
  for (const Transform& F : frames) lines.push_back({F.p + slide * F.R.col(2), F.R.col(2)});
  return lines;
}

std::vector<Transform> chain_frames(const Transform& base, const std::vector<DhParams>& rows) {
  std::vector<Transform> frames{base};
  for (const DhParams& p : rows)
    frames.push_back(frames.back() * dh_transform(DhConvention::classic, p));
  return frames;
}

TEST(Dh, ExtractionRecoversARandomSkewChain) {
  for (int trial = 0; trial < 200; ++trial) {
    const Transform base{
        rot_z(test::uniform(-3, 3)) * rot_x(test::uniform(-3, 3)),
        {test::uniform(-100, 100), test::uniform(-100, 100), test::uniform(-100, 100)}};
    std::vector<DhParams> rows;
    for (int i = 0; i < 6; ++i) {
      rows.push_back({test::uniform(-3.1, 3.1), test::uniform(-200, 200), test::uniform(5, 300),
                      test::uniform(0.2, 2.9) * (i % 2 ? 1 : -1)});
    }
    const std::vector<Transform> frames = chain_frames(base, rows);
    // Frame 0's origin is where the first axis line's point is; later points anywhere on their
    // line.
    std::vector<AxisLine> lines = axes_of(frames, 0);
    for (std::size_t i = 1; i < lines.size(); ++i)
      lines[i].point += test::uniform(-50, 50) * lines[i].direction;
    const DhExtraction dh = extract_dh(lines, base.R.col(0));
    ASSERT_EQ(dh.joints.size(), rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      EXPECT_EQ(dh.cases[i], DhCase::skew);
      EXPECT_NEAR(dh.joints[i].theta_rad, rows[i].theta_rad, 1e-9);
      EXPECT_NEAR(dh.joints[i].d_mm, rows[i].d_mm, 1e-8);
      EXPECT_NEAR(dh.joints[i].a_mm, rows[i].a_mm, 1e-8);
      EXPECT_NEAR(dh.joints[i].alpha_rad, rows[i].alpha_rad, 1e-9);
    }
    for (std::size_t i = 0; i < frames.size(); ++i)
      EXPECT_TRUE(dh.frames[i].is_approx(frames[i], 1e-8));
  }
}

TEST(Dh, FramesAreRebuiltByTheirParameters) {
  // Whatever the case, frames[i] = frames[i−1]·DH(θ, d, a, α), each z on its axis line, a ≥ 0.
  const std::vector<AxisLine> lines = {
      {{0, 0, 0}, {0, 0, 1}},       // base
      {{0, 0, 300}, {0, 1, 0}},     // intersects the base axis
      {{400, 0, 300}, {0, 1, 0}},   // parallel to the previous
      {{400, 0, 300}, {0, 2, 0}},   // coincident with the previous
      {{400, 50, 600}, {1, 0, 0}},  // skew
      {{0, 0, 0}, {0, 0, -1}},      // parallel again, anti-parallel direction
  };
  const DhExtraction dh = extract_dh(lines, {1, 0, 0});
  ASSERT_EQ(dh.frames.size(), lines.size());
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const Transform& F = dh.frames[i];
    const Eigen::Vector3d dir = lines[i].direction.normalized();
    EXPECT_TRUE(test::near(F.R.col(2), dir, 1e-12)) << i;
    EXPECT_NEAR((F.p - lines[i].point).cross(dir).norm(), 0, 1e-9) << i;  // origin on the line
    EXPECT_NEAR(F.R.determinant(), 1, 1e-12);
    if (i > 0) {
      EXPECT_GE(dh.joints[i - 1].a_mm, 0);
      EXPECT_TRUE(dh.frames[i].is_approx(
          dh.frames[i - 1] * dh_transform(DhConvention::classic, dh.joints[i - 1]), 1e-9))
          << i;
    }
  }
  EXPECT_EQ(dh.cases[0], DhCase::intersecting);
  EXPECT_EQ(dh.cases[1], DhCase::parallel);
  EXPECT_EQ(dh.cases[2], DhCase::coincident);
  EXPECT_EQ(dh.cases[3], DhCase::skew);
  EXPECT_EQ(dh.cases[4], DhCase::skew);
  // Hand-worked values: z0 = z, z1 = y meeting at (0, 0, 300): d1 = 300, a1 = 0,
  // x1 = z × y = −x, so θ1 = 180° and α1 = angle z → y about −x = +90°.
  EXPECT_NEAR(dh.joints[0].d_mm, 300, 1e-12);
  EXPECT_NEAR(dh.joints[0].a_mm, 0, 1e-12);
  EXPECT_NEAR(rad_to_deg(dh.joints[0].theta_rad), 180, 1e-12);
  EXPECT_NEAR(rad_to_deg(dh.joints[0].alpha_rad), 90, 1e-12);
  // Parallel y axes 400 apart along x: the normal through o1, a = 400, d = 0, α = 0.
  EXPECT_NEAR(dh.joints[1].a_mm, 400, 1e-12);
  EXPECT_NEAR(dh.joints[1].d_mm, 0, 1e-12);
  EXPECT_NEAR(dh.joints[1].alpha_rad, 0, 1e-12);
  // Coincident: nothing moves.
  EXPECT_NEAR(dh.joints[2].a_mm, 0, 1e-12);
  EXPECT_NEAR(dh.joints[2].d_mm, 0, 1e-12);
  EXPECT_NEAR(dh.joints[2].theta_rad, 0, 1e-12);
}

TEST(Dh, PlanarArmHasParallelAxes) {
  // Three parallel z axes at x = 0, 300, 550: the classic planar 3R arm.
  const DhExtraction dh = extract_dh(
      {{{0, 0, 0}, {0, 0, 1}}, {{300, 0, 0}, {0, 0, 1}}, {{550, 0, 0}, {0, 0, 1}}}, {1, 0, 0});
  EXPECT_EQ(dh.cases[0], DhCase::parallel);
  EXPECT_NEAR(dh.joints[0].a_mm, 300, 1e-12);
  EXPECT_NEAR(dh.joints[1].a_mm, 250, 1e-12);
  EXPECT_NEAR(dh.joints[1].theta_rad, 0, 1e-12);
  EXPECT_NEAR(dh.joints[1].alpha_rad, 0, 1e-12);
}

TEST(Dh, BadInputIsRefused) {
  EXPECT_THROW(extract_dh({}, {1, 0, 0}), std::invalid_argument);
  EXPECT_THROW(extract_dh({{{0, 0, 0}, {0, 0, 0}}}, {1, 0, 0}), std::invalid_argument);
  EXPECT_THROW(extract_dh({{{0, 0, 0}, {1, 0, 0}}}, {2, 0, 0}), std::invalid_argument);
  EXPECT_THROW(extract_dh({{{0, 0, 0}, {0, 0, 1}}, {{1, 0, 0}, {0, 0, 0}}}, {1, 0, 0}),
               std::invalid_argument);
}

}  // namespace
}  // namespace toolpose::kinematics
