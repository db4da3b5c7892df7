#pragma once
/// Forward kinematics as a product of factors, each a constant transform or an elementary motion.
///
/// A joint's transform origin · motion(q) · tip is a product of up to three factors. Most machine
/// joints move about or along a coordinate axis of their frame, and multiplying by such a motion
/// is cheap: T · Rot_k(θ) only mixes the two columns of R other than k (6 multiplications instead
/// of the 27 of a full product), T · Trans_k(d) adds d times column k to p. Constants are
/// classified once (identity, pure rotation, pure translation, general), so a factor costs only
/// what it does; a constant rotation by quarter turns only permutes and negates columns. Factors
/// of any other joint fall back to joint_transform.
///
/// Written out, a path through the tree is one list of factors: inverting a factor is exact for
/// the elementary motions (Rot_k(θ)⁻¹ = Rot_k(−θ)), and neighbouring constants multiply into one.

#include <array>
#include <memory>
#include <span>
#include <vector>

#include "toolpose/kinematics/joint.hpp"
#include "toolpose/kinematics/transform.hpp"

namespace toolpose::kinematics {

struct FkFactor {
  enum class Kind : unsigned char {
    constant,       ///< T
    rotate,         ///< Rot_axis(sign · q[value])
    translate,      ///< Trans_axis(sign · q[value])
    joint,          ///< joint_transform(*joint, q + value), any other joint
    joint_inverse,  ///< its inverse
  };
  Kind kind = Kind::constant;
  int axis = 2;
  double sign = 1;
  int value = 0;                       ///< index into the configuration vector
  std::shared_ptr<const Joint> joint;  ///< kinds joint and joint_inverse (shared on copy)
  Transform T;                         ///< constant
  bool rotates = false;                ///< constant with T.R ≠ I
  bool translates = false;             ///< constant with T.p ≠ 0
  /// A constant rotation by quarter turns (entries 0 and ±1 only, as most tool mounts) is a signed
  /// permutation: column j of R·T.R is sign[j] · column source[j] of R, no multiplication needed.
  bool permutes = false;
  std::array<int, 3> source{0, 1, 2};
  std::array<double, 3> column_sign{1, 1, 1};
};

/// A constant factor, classified.
FkFactor constant_factor(const Transform& T);

/// The factors of joint `j` whose values start at q[value]: origin (unless the identity), motion
/// (unless fixed), tip (if any); or, for a joint that is not 1-DoF about or along a coordinate
/// axis, one factor holding a copy of the joint.
void append_joint_factors(const Joint& j, int value, std::vector<FkFactor>& out);

/// The inverse of a factor.
FkFactor inverse(const FkFactor& f);

/// Multiplies neighbouring constants into one and drops constants that are exactly the identity.
std::vector<FkFactor> fold_constants(std::span<const FkFactor> factors);

/// T ← T · factor(q).
void apply(const FkFactor& f, const double* q, Transform& T);

/// T ← T · factors[0](q) · factors[1](q) · …
void apply(std::span<const FkFactor> factors, const double* q, Transform& T);

/// The product of all factors, starting from the identity (the first factor is not multiplied
/// but set).
Transform product(std::span<const FkFactor> factors, const double* q);

}  // namespace toolpose::kinematics
