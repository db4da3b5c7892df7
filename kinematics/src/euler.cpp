#include "toolpose/kinematics/euler.hpp"

#include <array>
#include <cfloat>
#include <cmath>

#include "toolpose/kinematics/angles.hpp"
#include "toolpose/kinematics/rotation.hpp"

namespace toolpose::kinematics {
namespace {

struct OrderInfo {
  std::string_view name;
  std::string_view digits;
  std::array<int, 3> axes;  // axis of a1, a2, a3
};

constexpr std::array<OrderInfo, 12> kOrders{{
    {"XYZ", "123", {0, 1, 2}},
    {"XZY", "132", {0, 2, 1}},
    {"YXZ", "213", {1, 0, 2}},
    {"YZX", "231", {1, 2, 0}},
    {"ZXY", "312", {2, 0, 1}},
    {"ZYX", "321", {2, 1, 0}},
    {"XYX", "121", {0, 1, 0}},
    {"XZX", "131", {0, 2, 0}},
    {"YXY", "212", {1, 0, 1}},
    {"YZY", "232", {1, 2, 1}},
    {"ZXZ", "313", {2, 0, 2}},
    {"ZYZ", "323", {2, 1, 2}},
}};

const OrderInfo& info(EulerOrder order) {
  return kOrders[static_cast<std::size_t>(order)];
}

// Shoemake's singularity threshold, for doubles.
constexpr double kGimbalEpsilon = 16 * DBL_EPSILON;

// The coordinate permutation that maps the generic decompositions (XYZ and XYX) onto an order:
// generic axis 0 → first axis i, 1 → second axis j, 2 → the remaining axis k. With P the matrix
// whose columns are e_i, e_j, e_k, an order's matrix satisfies Pᵀ·R·P =
// R_x(s·a1)·R_y(s·a2)·R_{z|x}(s·a3) where s = det P = +1 for cyclic (i, j, k) and −1 otherwise: a
// reflection turns every rotation the other way.
struct Permutation {
  std::array<int, 3> idx;
  double parity;
};

Permutation permutation(EulerOrder order) {
  const auto& a = info(order).axes;
  const int i = a[0];
  const int j = a[1];
  const int k = 3 - i - j;
  const bool cyclic = (j == (i + 1) % 3);
  return {{i, j, k}, cyclic ? 1.0 : -1.0};
}

// R = Rx(a1)·Ry(a2)·Rz(a3):
//   [[ c2c3,             −c2s3,             s2   ],
//    [ c1s3 + s1s2c3,    c1c3 − s1s2s3,    −s1c2 ],
//    [ s1s3 − c1s2c3,    s1c3 + c1s2s3,     c1c2 ]]
Eigen::Vector3d decompose_xyz(const Eigen::Matrix3d& M) {
  const double c2 = std::hypot(M(0, 0), M(0, 1));
  if (c2 <= kGimbalEpsilon) {
    // Gimbal lock: a3 = 0, so M = Rx(a1)·Ry(±π/2) and M's middle column is Rx(a1)·e_y.
    const double a2 = M(0, 2) > 0 ? kHalfPi : -kHalfPi;
    return {std::atan2(M(2, 1), M(1, 1)), a2, 0.0};
  }
  // Day: a1 from the last column, then a3 solved against that very a1.
  const double a1 = std::atan2(-M(1, 2), M(2, 2));
  const double a2 = std::atan2(M(0, 2), c2);
  const auto [s1, c1] = sin_cos(a1);
  const double a3 = std::atan2(c1 * M(1, 0) + s1 * M(2, 0), c1 * M(1, 1) + s1 * M(2, 1));
  return {a1, a2, a3};
}

// R = Rx(a1)·Ry(a2)·Rx(a3):
//   [[ c2,      s2s3,               s2c3             ],
//    [ s1s2,    c1c3 − s1c2s3,     −c1s3 − s1c2c3    ],
//    [ −c1s2,   s1c3 + c1c2s3,     −s1s3 + c1c2c3    ]]
Eigen::Vector3d decompose_xyx(const Eigen::Matrix3d& M) {
  const double s2 = std::hypot(M(0, 1), M(0, 2));
  if (s2 <= kGimbalEpsilon) {
    // Gimbal lock: a3 = 0, M = Rx(a1)·Ry(0 or π); the middle column is Rx(a1)·e_y.
    const double a2 = M(0, 0) > 0 ? 0.0 : kPi;
    return {std::atan2(M(2, 1), M(1, 1)), a2, 0.0};
  }
  const double a1 = std::atan2(M(1, 0), -M(2, 0));
  const double a2 = std::atan2(s2, M(0, 0));
  const auto [s1, c1] = sin_cos(a1);
  const double a3 = std::atan2(-(c1 * M(1, 2) + s1 * M(2, 2)), c1 * M(1, 1) + s1 * M(2, 1));
  return {a1, a2, a3};
}

// atan2 returns (−π, π]; negating may give −π, which is in range as well, but keep +π.
double tidy(double a) {
  return a == -kPi ? kPi : a;
}

}  // namespace

std::optional<EulerOrder> parse_euler_order(std::string_view name) {
  for (std::size_t n = 0; n < kOrders.size(); ++n) {
    const auto& o = kOrders[n];
    bool match = name.size() == 3;
    for (std::size_t c = 0; match && c < 3; ++c) {
      const char ch = name[c];
      const char upper = (ch >= 'a' && ch <= 'z') ? static_cast<char>(ch - 'a' + 'A') : ch;
      match = upper == o.name[c];
    }
    if (match || name == o.digits) return static_cast<EulerOrder>(n);
  }
  return std::nullopt;
}

std::string_view to_string(EulerOrder order) {
  return info(order).name;
}

bool is_proper_euler(EulerOrder order) {
  const auto& a = info(order).axes;
  return a[0] == a[2];
}

Eigen::Matrix3d euler_to_matrix(EulerOrder order, const Eigen::Vector3d& angles_rad) {
  const auto& a = info(order).axes;
  return rot_axis(a[0], angles_rad[0]) * rot_axis(a[1], angles_rad[1]) *
         rot_axis(a[2], angles_rad[2]);
}

Eigen::Vector3d matrix_to_euler(EulerOrder order, const Eigen::Matrix3d& R) {
  const Permutation P = permutation(order);
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M(r, c) = R(P.idx[r], P.idx[c]);
  }
  if (!is_proper_euler(order)) {
    const Eigen::Vector3d b = decompose_xyz(M);
    return {tidy(P.parity * b[0]), P.parity * b[1], tidy(P.parity * b[2])};
  }
  Eigen::Vector3d b = decompose_xyx(M);
  if (P.parity > 0) return {tidy(b[0]), b[1], tidy(b[2])};
  // Odd permutation: R = R_i(−b1)·R_j(−b2)·R_i(−b3). Bring a2 back into [0, π] with
  // R_j(−b) = R_i(π)·R_j(b)·R_i(π). In gimbal lock R_j(±π) are equal and a3 = 0 must stay.
  if (b[2] == 0.0 && (b[1] == 0.0 || b[1] == kPi)) return {tidy(-b[0]), b[1], 0.0};
  return {tidy(wrap_rad(kPi - b[0])), b[1], tidy(wrap_rad(kPi - b[2]))};
}

Eigen::Matrix3d rpy_to_matrix(double roll_rad, double pitch_rad, double yaw_rad) {
  return rot_z(yaw_rad) * rot_y(pitch_rad) * rot_x(roll_rad);
}

}  // namespace toolpose::kinematics
