#include "toolpose/kinematics/quaternion.hpp"

#include <cmath>
#include <stdexcept>

#include "toolpose/kinematics/angles.hpp"

namespace toolpose::kinematics {
namespace {

Quaternion make(double w, const Eigen::Vector3d& v) {
  return {w, v.x(), v.y(), v.z()};
}

void require_nonzero(double norm, const char* what) {
  if (!(norm > 0) || !std::isfinite(norm)) {
    throw std::invalid_argument(std::string(what) + ": the quaternion must be finite and non-zero");
  }
}

}  // namespace

Quaternion quat_multiply(const Quaternion& a, const Quaternion& b) {
  const Eigen::Vector3d va = a.vec();
  const Eigen::Vector3d vb = b.vec();
  return make(a.w() * b.w() - va.dot(vb), a.w() * vb + b.w() * va + va.cross(vb));
}

Quaternion quat_conjugate(const Quaternion& q) {
  return make(q.w(), -q.vec());
}

double quat_norm(const Quaternion& q) {
  return std::sqrt(q.coeffs().squaredNorm());
}

Quaternion quat_inverse(const Quaternion& q) {
  const double n2 = q.coeffs().squaredNorm();
  require_nonzero(n2, "quat_inverse");
  const Quaternion c = quat_conjugate(q);
  return {c.w() / n2, c.x() / n2, c.y() / n2, c.z() / n2};
}

Eigen::Vector3d quat_rotate(const Quaternion& q, const Eigen::Vector3d& p) {
  return quat_multiply(quat_multiply(q, make(0, p)), quat_conjugate(q)).vec();
}

Quaternion quat_normalized(const Quaternion& q) {
  const double n = quat_norm(q);
  require_nonzero(n, "quat_normalized");
  return {q.w() / n, q.x() / n, q.y() / n, q.z() / n};
}

Quaternion quat_canonical(const Quaternion& q) {
  const double c[4] = {q.w(), q.x(), q.y(), q.z()};
  for (double v : c) {
    if (v > 0) break;
    // The first non-zero component decides; −0 counts as zero.
    if (v < 0) return {-q.w(), -q.x(), -q.y(), -q.z()};
  }
  return q;
}

bool quat_same_rotation(const Quaternion& q1, const Quaternion& q2, double tolerance) {
  return 1.0 - std::abs(q1.dot(q2)) <= tolerance;
}

Quaternion quat_from_matrix(const Eigen::Matrix3d& R) {
  const double trace = R.trace();
  double w, x, y, z;
  // Pick the largest of 4w², 4x², 4y², 4z² (1 + trace, 1 + 2r_ii − trace) to divide by.
  if (trace >= R(0, 0) && trace >= R(1, 1) && trace >= R(2, 2)) {
    const double s = 2 * std::sqrt(1 + trace);  // 4w
    w = s / 4;
    x = (R(2, 1) - R(1, 2)) / s;
    y = (R(0, 2) - R(2, 0)) / s;
    z = (R(1, 0) - R(0, 1)) / s;
  } else if (R(0, 0) >= R(1, 1) && R(0, 0) >= R(2, 2)) {
    const double s = 2 * std::sqrt(1 + R(0, 0) - R(1, 1) - R(2, 2));  // 4x
    w = (R(2, 1) - R(1, 2)) / s;
    x = s / 4;
    y = (R(0, 1) + R(1, 0)) / s;
    z = (R(0, 2) + R(2, 0)) / s;
  } else if (R(1, 1) >= R(2, 2)) {
    const double s = 2 * std::sqrt(1 + R(1, 1) - R(0, 0) - R(2, 2));  // 4y
    w = (R(0, 2) - R(2, 0)) / s;
    x = (R(0, 1) + R(1, 0)) / s;
    y = s / 4;
    z = (R(1, 2) + R(2, 1)) / s;
  } else {
    const double s = 2 * std::sqrt(1 + R(2, 2) - R(0, 0) - R(1, 1));  // 4z
    w = (R(1, 0) - R(0, 1)) / s;
    x = (R(0, 2) + R(2, 0)) / s;
    y = (R(1, 2) + R(2, 1)) / s;
    z = s / 4;
  }
  return quat_canonical(Quaternion(w, x, y, z));
}

Quaternion quat_from_matrix_diagonal(const Eigen::Matrix3d& R) {
  auto half_sqrt = [](double v) { return 0.5 * std::sqrt(std::max(0.0, v)); };
  const double w = half_sqrt(1 + R(0, 0) + R(1, 1) + R(2, 2));
  double x = half_sqrt(1 + R(0, 0) - R(1, 1) - R(2, 2));
  double y = half_sqrt(1 - R(0, 0) + R(1, 1) - R(2, 2));
  double z = half_sqrt(1 - R(0, 0) - R(1, 1) + R(2, 2));
  // With w ≥ 0: 4wx = r21 − r12, 4wy = r02 − r20, 4wz = r10 − r01. At w = 0 those vanish and the
  // signs come from the products 4xy = r01 + r10, 4xz = r02 + r20 relative to the first non-zero.
  auto sign_of = [](double v) { return v < 0 ? -1.0 : 1.0; };
  if (w > 1e-6) {
    x *= sign_of(R(2, 1) - R(1, 2));
    y *= sign_of(R(0, 2) - R(2, 0));
    z *= sign_of(R(1, 0) - R(0, 1));
  } else if (x > 0) {
    y *= sign_of(R(0, 1) + R(1, 0));
    z *= sign_of(R(0, 2) + R(2, 0));
  } else if (y > 0) {
    z *= sign_of(R(1, 2) + R(2, 1));
  }
  return quat_canonical(Quaternion(w, x, y, z));
}

Eigen::Matrix3d matrix_from_quat(const Quaternion& q) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  Eigen::Matrix3d R;
  R << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),   //
      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  return R;
}

Quaternion quat_from_axis_angle(const Eigen::Vector3d& axis, double angle_rad) {
  const double norm = axis.norm();
  require_nonzero(norm, "quat_from_axis_angle (axis)");
  const auto [s, c] = sin_cos(angle_rad / 2);
  return make(c, axis / norm * s);
}

AxisAngle axis_angle_from_quat(const Quaternion& q_in) {
  const Quaternion q = quat_canonical(q_in);
  const double vn = q.vec().norm();
  if (vn == 0.0) return {Eigen::Vector3d::UnitZ(), 0.0};
  // atan2 keeps full relative accuracy at both ends, unlike acos(w) near 0 or asin(|v|) near π.
  return {q.vec() / vn, 2 * std::atan2(vn, q.w())};
}

Quaternion quat_slerp(const Quaternion& q0, const Quaternion& q1_in, double t) {
  Quaternion q1 = q1_in;
  double cos_half = q0.dot(q1);
  if (cos_half < 0) {  // the shorter arc: q1 and −q1 are the same rotation
    q1.coeffs() = -q1.coeffs();
    cos_half = -cos_half;
  }
  double k0, k1;
  if (cos_half > 1 - 1e-9) {
    k0 = 1 - t;
    k1 = t;
  } else {
    const double half = std::acos(cos_half);
    const double s = std::sin(half);
    k0 = std::sin((1 - t) * half) / s;
    k1 = std::sin(t * half) / s;
  }
  Quaternion r;
  r.coeffs() = k0 * q0.coeffs() + k1 * q1.coeffs();
  return quat_normalized(r);
}

}  // namespace toolpose::kinematics
