#include "toolpose/kinematics/joint.hpp"

#include <cmath>
#include <stdexcept>

#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/axis_angle.hpp"
#include "toolpose/kinematics/quaternion.hpp"
#include "toolpose/kinematics/rotation.hpp"

namespace toolpose::kinematics {
namespace {

constexpr std::string_view kNoValues[] = {""};
constexpr std::string_view kAngle[] = {"angle"};
constexpr std::string_view kOffset[] = {"offset"};
constexpr std::string_view kCylindrical[] = {"angle", "offset"};
constexpr std::string_view kPlanar[] = {"x", "y", "angle"};
constexpr std::string_view kSpherical[] = {"qw", "qx", "qy", "qz"};
constexpr std::string_view kFloating[] = {"x", "y", "z", "qw", "qx", "qy", "qz"};

// Rotation about the joint axis; the elementary rotation when the axis is a coordinate axis, as on
// most machines, which is both cheaper and exact at quarter turns.
Eigen::Matrix3d axis_rotation(const Joint& j, double angle_rad) {
  if (j.coordinate_axis >= 0) return rot_axis(j.coordinate_axis, j.coordinate_sign * angle_rad);
  return rodrigues(j.axis, angle_rad);
}

// Rotation of a (not necessarily unit) quaternion given as four joint values.
Eigen::Matrix3d quat_values_rotation(const double* q) {
  const Quaternion raw(q[0], q[1], q[2], q[3]);
  const double norm = quat_norm(raw);
  if (!(norm > 0) || !std::isfinite(norm)) return Eigen::Matrix3d::Identity();
  return matrix_from_quat(Quaternion(q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm));
}

}  // namespace

std::string_view to_string(JointType type) {
  switch (type) {
    case JointType::fixed:
      return "fixed";
    case JointType::revolute:
      return "revolute";
    case JointType::continuous:
      return "continuous";
    case JointType::prismatic:
      return "prismatic";
    case JointType::screw:
      return "screw";
    case JointType::cylindrical:
      return "cylindrical";
    case JointType::planar:
      return "planar";
    case JointType::spherical:
      return "spherical";
    case JointType::floating:
      return "floating";
  }
  return "unknown";
}

std::span<const std::string_view> joint_value_names(JointType type) {
  switch (type) {
    case JointType::fixed:
      return {kNoValues, 0};
    case JointType::revolute:
    case JointType::continuous:
    case JointType::screw:
      return kAngle;
    case JointType::prismatic:
      return kOffset;
    case JointType::cylindrical:
      return kCylindrical;
    case JointType::planar:
      return kPlanar;
    case JointType::spherical:
      return kSpherical;
    case JointType::floating:
      return kFloating;
  }
  return {kNoValues, 0};
}

int joint_value_count(JointType type) {
  return static_cast<int>(joint_value_names(type).size());
}

bool joint_value_is_angle(JointType type, int value) {
  const auto names = joint_value_names(type);
  return value >= 0 && value < static_cast<int>(names.size()) && names[value] == "angle";
}

Joint make_joint(JointType type, const Transform& origin, const Eigen::Vector3d& axis,
                 double pitch_mm_per_rad) {
  const double norm = axis.norm();
  if (!(norm > 0) || !std::isfinite(norm)) {
    throw std::invalid_argument("joint axis must be a finite non-zero vector");
  }
  Joint j;
  j.type = type;
  j.origin = origin;
  j.axis = axis / norm;
  j.pitch_mm_per_rad = pitch_mm_per_rad;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(j.axis[k]) == 1.0) {
      j.coordinate_axis = k;
      j.coordinate_sign = j.axis[k];
    }
  }
  // In-plane basis for planar joints: u is the coordinate axis least aligned with the joint axis,
  // made perpendicular; v completes a right-handed (u, v, axis).
  Eigen::Index least = 0;
  j.axis.cwiseAbs().minCoeff(&least);
  Eigen::Vector3d u = Eigen::Vector3d::Unit(least);
  u = (u - j.axis * j.axis.dot(u)).normalized();
  j.plane_u = u;
  j.plane_v = j.axis.cross(u);
  return j;
}

Transform joint_motion(const Joint& j, const double* q) {
  switch (j.type) {
    case JointType::fixed:
      return {};
    case JointType::revolute:
    case JointType::continuous:
      return Transform::rotation(axis_rotation(j, q[0]));
    case JointType::prismatic:
      return Transform::translation(j.axis * q[0]);
    case JointType::screw:
      return {axis_rotation(j, q[0]), j.axis * (j.pitch_mm_per_rad * q[0])};
    case JointType::cylindrical:
      return {axis_rotation(j, q[0]), j.axis * q[1]};
    case JointType::planar:
      return {axis_rotation(j, q[2]), j.plane_u * q[0] + j.plane_v * q[1]};
    case JointType::spherical:
      return Transform::rotation(quat_values_rotation(q));
    case JointType::floating:
      return {quat_values_rotation(q + 3), Eigen::Vector3d(q[0], q[1], q[2])};
  }
  return {};
}

Transform joint_transform(const Joint& j, const double* q) {
  Transform T = j.origin * joint_motion(j, q);
  return j.has_tip ? T * j.tip : T;
}

namespace {

// The twists of the normalised quaternion q/|q| per unit rate of each raw component, about the
// motion frame's origin: ω = 2·vec(ṅ ⊗ n*) with ṅ = (e_k − n·n_k)/|q|, which for n = (w, x)
// and ṅ = (ẇ, ẋ) is 2·(w·ẋ − ẇ·x + x × ẋ).
void quaternion_twists(const double* q, Twist* out) {
  const Eigen::Vector4d raw(q[0], q[1], q[2], q[3]);
  const double norm = raw.norm();
  for (int k = 0; k < 4; ++k) out[k] = {};
  if (!(norm > 0) || !std::isfinite(norm)) return;
  const Eigen::Vector4d n = raw / norm;
  const Eigen::Vector3d x = n.tail<3>();
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector4d dn = (Eigen::Vector4d::Unit(k) - n * n[k]) / norm;
    const Eigen::Vector3d dx = dn.tail<3>();
    out[k].angular = 2 * (n[0] * dx - dn[0] * x + x.cross(dx));
  }
}

}  // namespace

void joint_twists(const Joint& j, const double* q, Twist* out) {
  // The motion's twists in the joint frame (after origin, before the motion) ...
  const int n = joint_value_count(j.type);
  for (int k = 0; k < n; ++k) out[k] = {};
  switch (j.type) {
    case JointType::fixed:
      return;
    case JointType::revolute:
    case JointType::continuous:
      out[0].angular = j.axis;
      break;
    case JointType::prismatic:
      out[0].linear = j.axis;
      break;
    case JointType::screw:
      out[0].angular = j.axis;
      out[0].linear = j.axis * j.pitch_mm_per_rad;
      break;
    case JointType::cylindrical:
      out[0].angular = j.axis;  // about the axis through the origin, which the offset slides on
      out[1].linear = j.axis;
      break;
    case JointType::planar: {
      out[0].linear = j.plane_u;
      out[1].linear = j.plane_v;
      // Rotation about the axis through the translated point c: v = −ω × c.
      const Eigen::Vector3d c = j.plane_u * q[0] + j.plane_v * q[1];
      out[2].angular = j.axis;
      out[2].linear = c.cross(j.axis);
      break;
    }
    case JointType::spherical:
      quaternion_twists(q, out);
      break;
    case JointType::floating: {
      for (int k = 0; k < 3; ++k) out[k].linear = Eigen::Vector3d::Unit(k);
      quaternion_twists(q + 3, out + 3);
      const Eigen::Vector3d t(q[0], q[1], q[2]);
      for (int k = 3; k < 7; ++k) out[k].linear = t.cross(out[k].angular);
      break;
    }
  }
  // ... carried into the parent frame by the origin (the adjoint: ω' = R·ω, v' = R·v + p × ω').
  // The tip comes after the motion and does not change its twist.
  for (int k = 0; k < n; ++k) {
    out[k].angular = j.origin.R * out[k].angular;
    out[k].linear = j.origin.R * out[k].linear + j.origin.p.cross(out[k].angular);
  }
}

}  // namespace toolpose::kinematics
