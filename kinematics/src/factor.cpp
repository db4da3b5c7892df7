#include "toolpose/kinematics/factor.hpp"

#include "toolpose/kinematics/angles.hpp"

namespace toolpose::kinematics {
namespace {

using Kind = FkFactor::Kind;

bool is_identity(const Transform& T) {
  return T.R == Eigen::Matrix3d::Identity() && T.p == Eigen::Vector3d::Zero();
}

// The axes after k in cyclic order: (k + 1) mod 3 and (k + 2) mod 3, without the divisions.
constexpr int kNext[3][2] = {{1, 2}, {2, 0}, {0, 1}};

// R ← R · Rot_k(angle): only the two columns other than k change.
void rotate_columns(Eigen::Matrix3d& R, int k, double angle_rad) {
  const SinCos sc = sin_cos(angle_rad);
  const int a = kNext[k][0];
  const int b = kNext[k][1];
  const Eigen::Vector3d ca = R.col(a);
  const Eigen::Vector3d cb = R.col(b);
  R.col(a) = sc.cos * ca + sc.sin * cb;
  R.col(b) = sc.cos * cb - sc.sin * ca;
}

}  // namespace

FkFactor constant_factor(const Transform& T) {
  FkFactor f;
  f.kind = Kind::constant;
  f.T = T;
  f.rotates = T.R != Eigen::Matrix3d::Identity();
  f.translates = T.p != Eigen::Vector3d::Zero();
  // Signed permutation: one ±1 per column, zeros elsewhere (with orthogonality that makes one per
  // row too).
  f.permutes = f.rotates;
  for (int j = 0; j < 3 && f.permutes; ++j) {
    int nonzero = 0;
    for (int i = 0; i < 3; ++i) {
      const double v = T.R(i, j);
      if (v == 0) continue;
      if (v != 1 && v != -1) f.permutes = false;
      f.source[j] = i;
      f.column_sign[j] = v;
      ++nonzero;
    }
    if (nonzero != 1) f.permutes = false;
  }
  return f;
}

void append_joint_factors(const Joint& j, int value, std::vector<FkFactor>& out) {
  const bool one_dof_about_coordinate_axis =
      j.coordinate_axis >= 0 && (j.type == JointType::revolute || j.type == JointType::continuous ||
                                 j.type == JointType::prismatic);
  FkFactor motion;
  motion.value = value;
  if (j.type != JointType::fixed && !one_dof_about_coordinate_axis) {
    // joint_transform includes origin and tip: the whole joint is this one factor.
    motion.kind = Kind::joint;
    motion.joint = std::make_shared<const Joint>(j);
    out.push_back(motion);
    return;
  }
  if (!is_identity(j.origin)) out.push_back(constant_factor(j.origin));
  if (j.type != JointType::fixed) {
    motion.kind = j.type == JointType::prismatic ? Kind::translate : Kind::rotate;
    motion.axis = j.coordinate_axis;
    motion.sign = j.coordinate_sign;
    out.push_back(motion);
  }
  if (j.has_tip && !is_identity(j.tip)) out.push_back(constant_factor(j.tip));
}

FkFactor inverse(const FkFactor& f) {
  FkFactor inv = f;
  switch (f.kind) {
    case Kind::constant:
      return constant_factor(f.T.inverse());
    case Kind::rotate:
    case Kind::translate:
      inv.sign = -f.sign;
      break;
    case Kind::joint:
      inv.kind = Kind::joint_inverse;
      break;
    case Kind::joint_inverse:
      inv.kind = Kind::joint;
      break;
  }
  return inv;
}

std::vector<FkFactor> fold_constants(std::span<const FkFactor> factors) {
  std::vector<FkFactor> out;
  for (const FkFactor& f : factors) {
    if (f.kind == Kind::constant && !out.empty() && out.back().kind == Kind::constant) {
      out.back() = constant_factor(out.back().T * f.T);
    } else {
      out.push_back(f);
    }
    if (out.back().kind == Kind::constant && !out.back().rotates && !out.back().translates) {
      out.pop_back();
    }
  }
  return out;
}

namespace {

// T ← T · factor(q); inline here so that product() runs without a call per factor.
[[gnu::always_inline]] inline void apply_inline(const FkFactor& f, const double* q, Transform& T) {
  switch (f.kind) {
    case Kind::constant:
      if (f.translates) T.p.noalias() += T.R * f.T.p;
      if (f.permutes) {
        const Eigen::Matrix3d R = T.R;
        for (int j = 0; j < 3; ++j) T.R.col(j) = f.column_sign[j] * R.col(f.source[j]);
      } else if (f.rotates) {
        T.R = T.R * f.T.R;
      }
      return;
    case Kind::rotate:
      rotate_columns(T.R, f.axis, f.sign * q[f.value]);
      return;
    case Kind::translate:
      T.p += T.R.col(f.axis) * (f.sign * q[f.value]);
      return;
    case Kind::joint:
      T = T * joint_transform(*f.joint, q + f.value);
      return;
    case Kind::joint_inverse:
      T = T * joint_transform(*f.joint, q + f.value).inverse();
      return;
  }
}

// R ← Rot_k(angle), written entry by entry (only the 2×2 block of the axes other than k moves).
inline void set_rotation(Eigen::Matrix3d& R, int k, double angle_rad) {
  const SinCos sc = sin_cos(angle_rad);
  const int a = kNext[k][0];
  const int b = kNext[k][1];
  R.setIdentity();
  R(a, a) = sc.cos;
  R(b, a) = sc.sin;
  R(a, b) = -sc.sin;
  R(b, b) = sc.cos;
}

}  // namespace

void apply(const FkFactor& f, const double* q, Transform& T) {
  apply_inline(f, q, T);
}

void apply(std::span<const FkFactor> factors, const double* q, Transform& T) {
  for (const FkFactor& f : factors) apply_inline(f, q, T);
}

Transform product(std::span<const FkFactor> factors, const double* q) {
  Transform T;
  if (factors.empty()) return T;
  // The first factor is the product so far: set, not multiplied into the identity.
  const FkFactor& first = factors.front();
  switch (first.kind) {
    case Kind::constant:
      T = first.T;
      break;
    case Kind::rotate:
      set_rotation(T.R, first.axis, first.sign * q[first.value]);
      break;
    case Kind::translate:
      T.p[first.axis] = first.sign * q[first.value];
      break;
    default:
      apply_inline(first, q, T);
      break;
  }
  for (std::size_t i = 1; i < factors.size(); ++i) apply_inline(factors[i], q, T);
  return T;
}

}  // namespace toolpose::kinematics
