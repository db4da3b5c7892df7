#include "toolpose/kinematics/dh.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "toolpose/kinematics/rotation.hpp"

namespace toolpose::kinematics {
namespace {

Eigen::Vector3d unit(const Eigen::Vector3d& v, const std::string& what) {
  const double n = v.norm();
  if (!(n > kDhTolerance) || !std::isfinite(n)) {
    throw std::invalid_argument(what + " must be a finite non-zero vector");
  }
  return v / n;
}

// The signed angle from unit vector u to unit vector v about unit axis n (both ⊥ n), in (−π, π].
double signed_angle(const Eigen::Vector3d& u, const Eigen::Vector3d& v, const Eigen::Vector3d& n) {
  return std::atan2(u.cross(v).dot(n), u.dot(v));
}

Transform frame_from(const Eigen::Vector3d& o, const Eigen::Vector3d& x, const Eigen::Vector3d& z) {
  Transform T;
  T.R.col(0) = x;
  T.R.col(1) = z.cross(x);
  T.R.col(2) = z;
  T.p = o;
  return T;
}

}  // namespace

Transform dh_transform(DhConvention convention, const DhParams& p) {
  const Transform rot_theta = Transform::rotation(rot_z(p.theta_rad));
  const Transform trans_d = Transform::translation({0, 0, p.d_mm});
  const Transform trans_a = Transform::translation({p.a_mm, 0, 0});
  const Transform rot_alpha = Transform::rotation(rot_x(p.alpha_rad));
  if (convention == DhConvention::classic) return rot_theta * trans_d * trans_a * rot_alpha;
  return rot_alpha * trans_a * rot_theta * trans_d;
}

std::string_view to_string(DhCase c) {
  switch (c) {
    case DhCase::skew:
      return "skew";
    case DhCase::intersecting:
      return "intersecting";
    case DhCase::parallel:
      return "parallel";
    case DhCase::coincident:
      return "coincident";
  }
  return "unknown";
}

DhExtraction extract_dh(const std::vector<AxisLine>& axes, const Eigen::Vector3d& base_x) {
  if (axes.empty()) throw std::invalid_argument("extract_dh: at least one axis is needed");
  DhExtraction out;

  Eigen::Vector3d z_prev = unit(axes[0].direction, "axes[0].direction");
  const Eigen::Vector3d bx = unit(base_x, "base_x");
  const Eigen::Vector3d x0 = bx - z_prev * z_prev.dot(bx);
  if (x0.norm() <= kDhTolerance) {
    throw std::invalid_argument("base_x is parallel to axes[0]: it cannot give frame 0 an x axis");
  }
  Eigen::Vector3d x_prev = x0.normalized();
  Eigen::Vector3d o_prev = axes[0].point;
  out.frames.push_back(frame_from(o_prev, x_prev, z_prev));

  for (std::size_t i = 1; i < axes.size(); ++i) {
    const Eigen::Vector3d z = unit(axes[i].direction, "axes[" + std::to_string(i) + "].direction");
    const Eigen::Vector3d delta = axes[i].point - o_prev;
    const Eigen::Vector3d n = z_prev.cross(z);
    DhParams p;
    Eigen::Vector3d x;
    DhCase c;
    if (n.norm() > kDhTolerance) {
      // x̂ ∥ ẑᵢ₋₁ × ẑᵢ; its sign makes aᵢ = Δ·x̂ ≥ 0.
      x = n.normalized();
      double a = delta.dot(x);
      if (a < 0) {
        x = -x;
        a = -a;
      }
      c = a > kDhTolerance ? DhCase::skew : DhCase::intersecting;
      if (c == DhCase::intersecting) {
        x = n.normalized();
        a = 0;
      }
      // Δ = dᵢẑᵢ₋₁ + aᵢx̂ − λẑᵢ; dotting with ẑᵢ × x̂ removes the last two terms.
      const Eigen::Vector3d zx = z.cross(x);
      p.d_mm = delta.dot(zx) / z_prev.dot(zx);
      p.a_mm = a;
    } else {
      // Parallel: the component of Δ across the axis is the common normal through oᵢ₋₁.
      const Eigen::Vector3d across = delta - z_prev * z_prev.dot(delta);
      if (across.norm() > kDhTolerance) {
        c = DhCase::parallel;
        x = across.normalized();
        p.a_mm = across.norm();
        p.d_mm = 0;
      } else {
        c = DhCase::coincident;
        x = x_prev;
        p.a_mm = 0;
        p.d_mm = z_prev.dot(delta);
      }
    }
    p.theta_rad = signed_angle(x_prev, x, z_prev);
    p.alpha_rad = signed_angle(z_prev, z, x);
    const Eigen::Vector3d o = o_prev + p.d_mm * z_prev + p.a_mm * x;

    out.joints.push_back(p);
    out.cases.push_back(c);
    out.frames.push_back(frame_from(o, x, z));
    o_prev = o;
    x_prev = x;
    z_prev = z;
  }
  return out;
}

}  // namespace toolpose::kinematics
