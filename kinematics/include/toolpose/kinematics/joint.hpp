#pragma once
/// Joints: a fixed origin transform followed by the joint's motion.
///
/// T_parent_child(q) = origin · motion(q) · tip. `tip` is the identity except for joints given by
/// classic Denavit–Hartenberg parameters, whose motion (about or along the parent's z axis) comes
/// before the constant part: Rot_z(θ+q)·Trans_z(d)·Trans_x(a)·Rot_x(α) = Rot_z(q)·DH(θ, d, a, α).
///
/// Joint values, in the order they take in the configuration vector (units: rad and mm):
/// | type        | values                         | motion                                      |
/// |-------------|--------------------------------|---------------------------------------------|
/// | fixed       | —                              | identity                                    |
/// | revolute    | angle                          | rotation about axis                         |
/// | continuous  | angle                          | rotation about axis (no limits)             |
/// | prismatic   | offset                         | translation along axis                      |
/// | screw       | angle                          | rotation about axis + pitch·angle/2π along  |
/// | cylindrical | angle, offset (1R1T)           | rotation about and translation along axis   |
/// | planar      | x, y, angle (1R2T)             | translation in the plane ⊥ axis, then       |
/// |             |                                | rotation about axis                         |
/// | spherical   | qw, qx, qy, qz (3R, unit quat) | rotation by the (normalised) quaternion     |
/// | floating    | x, y, z, qw, qx, qy, qz (3R3T) | translation, then rotation by the quaternion|
/// For planar joints the plane's in-plane directions u, v are fixed when the joint is made
/// (u ⊥ axis, v = axis × u; for axis z they are x and y).

#include <array>
#include <span>
#include <string_view>

#include <Eigen/Core>

#include "toolpose/kinematics/transform.hpp"

namespace toolpose::kinematics {

enum class JointType {
  fixed,
  revolute,
  continuous,
  prismatic,
  screw,
  cylindrical,
  planar,
  spherical,
  floating
};

/// "fixed", "revolute", ... as in the machine file.
std::string_view to_string(JointType type);

/// Number of joint values (entries of the configuration vector) a joint of this type takes.
int joint_value_count(JointType type);

/// True when the joint's values include an angle in radians at index `value` (for unit display).
bool joint_value_is_angle(JointType type, int value);

/// Names of a joint type's values ("angle", "offset", "x", "qw", ...), in configuration order.
std::span<const std::string_view> joint_value_names(JointType type);

struct Joint {
  JointType type = JointType::fixed;
  Transform origin;                                 ///< parent → joint frame, constant
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< unit, in the joint frame
  double pitch_mm_per_rad = 0;                      ///< screw joints only
  Transform tip;                                    ///< constant part after the motion
  bool has_tip = false;                             ///< tip is not the identity

  /// When the axis is ±e_k: k and the sign, so the motion uses the elementary rotation; else −1.
  int coordinate_axis = -1;
  double coordinate_sign = 1;

  /// In-plane directions for planar joints (u ⊥ axis, v = axis × u), set by make_joint.
  Eigen::Vector3d plane_u = Eigen::Vector3d::UnitX();
  Eigen::Vector3d plane_v = Eigen::Vector3d::UnitY();
};

/// A joint with a normalised axis and its planar basis. Throws std::invalid_argument when the axis
/// is zero or not finite.
Joint make_joint(JointType type, const Transform& origin, const Eigen::Vector3d& axis,
                 double pitch_mm_per_rad = 0);

/// The motion of joint `j` for its values `q` (joint_value_count(j.type) of them).
Transform joint_motion(const Joint& j, const double* q);

/// T_parent_child(q) = origin · motion(q) · tip.
Transform joint_transform(const Joint& j, const double* q);

/// A spatial twist, the velocity of a moving frame as seen from a fixed one: Ṫ·T⁻¹ =
/// [[ω×, v], [0, 0]], so a point x (fixed-frame coordinates) carried by the motion moves at
/// ω × x + v. Units: rad/s and mm/s per unit rate of the value it belongs to.
struct Twist {
  Eigen::Vector3d angular = Eigen::Vector3d::Zero();
  Eigen::Vector3d linear = Eigen::Vector3d::Zero();
};

/// The most values a joint takes (floating: x, y, z, qw, qx, qy, qz).
inline constexpr int kMaxJointValues = 7;

/// The twists of T_parent_child(q), in the parent frame, per unit rate of each of the joint's
/// values: out[k] = ∂T/∂q_k · T⁻¹ (joint_value_count(j.type) entries). Exact: for the
/// quaternion values of spherical and floating joints, the rate of change of the normalised
/// quaternion (ω = 2·vec(q̇ ⊗ q*)), as joint_motion normalises them.
void joint_twists(const Joint& j, const double* q, Twist* out);

}  // namespace toolpose::kinematics
