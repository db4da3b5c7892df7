#pragma once
/// Unit quaternions q = (w, v) = w + xi + yj + zk for rotations, on top of Eigen::Quaterniond.
///
/// The product in scalar+vector form is (w1, v1)(w2, v2) = (w1w2 − v1·v2, w1v2 + w2v1 + v1 × v2).
/// A point p rotates as p' = q·(0, p)·q*. q and −q are the same rotation (the double cover), so
/// comparisons go through |q1·q2| and output uses the canonical sign: w > 0, or when w = 0 the
/// first non-zero of x, y, z positive.

#include <Eigen/Geometry>

#include "toolpose/kinematics/axis_angle.hpp"

namespace toolpose::kinematics {

using Quaternion = Eigen::Quaterniond;

/// The Hamilton product in scalar+vector form, written out (cross-checked against Eigen's).
Quaternion quat_multiply(const Quaternion& a, const Quaternion& b);

/// (w, −v).
Quaternion quat_conjugate(const Quaternion& q);

/// √(w² + x² + y² + z²).
double quat_norm(const Quaternion& q);

/// q* / |q|²; the conjugate for a unit quaternion. q must be non-zero.
Quaternion quat_inverse(const Quaternion& q);

/// p' = q·(0, p)·q* for a unit quaternion q.
Eigen::Vector3d quat_rotate(const Quaternion& q, const Eigen::Vector3d& p);

/// q / |q|, to bring a quaternion back to unit length after many products. q must be non-zero.
Quaternion quat_normalized(const Quaternion& q);

/// The canonical sign of q: w > 0, or w = 0 and the first non-zero of x, y, z positive.
Quaternion quat_canonical(const Quaternion& q);

/// True when q1 and q2 are the same rotation (q1 = ±q2) within `tolerance` on 1 − |q1·q2|.
bool quat_same_rotation(const Quaternion& q1, const Quaternion& q2, double tolerance = 1e-12);

/// Rotation matrix → unit quaternion by the robust largest-diagonal method (Shepperd): the largest
/// of w², x², y², z² is taken from the diagonal, so the division is never by a small number.
/// Result in canonical sign.
Quaternion quat_from_matrix(const Eigen::Matrix3d& R);

/// The lecture's method, for cross-checking: the magnitudes of w, x, y, z from the diagonal
/// (|w| = ½√(1 + r00 + r11 + r22), |x| = ½√(1 + r00 − r11 − r22), ...) and the signs of x, y, z
/// from the off-diagonal differences (sign(r21 − r12), ...) relative to w ≥ 0. Loses accuracy when
/// w → 0; result in canonical sign.
Quaternion quat_from_matrix_diagonal(const Eigen::Matrix3d& R);

/// The rotation matrix of a unit quaternion, written out:
/// [[1−2(y²+z²), 2(xy−wz), 2(xz+wy)], [2(xy+wz), 1−2(x²+z²), 2(yz−wx)], [2(xz−wy), 2(yz+wx),
/// 1−2(x²+y²)]].
Eigen::Matrix3d matrix_from_quat(const Quaternion& q);

/// (cos α/2, n̂ sin α/2). The axis must be non-zero; it is normalised here.
Quaternion quat_from_axis_angle(const Eigen::Vector3d& axis, double angle_rad);

/// The axis and angle of a unit quaternion: angle = 2·atan2(|v|, |w|) in [0, π] (canonical sign
/// first), axis v/|v|, or [0, 0, 1] at angle 0.
AxisAngle axis_angle_from_quat(const Quaternion& q);

/// Spherical linear interpolation from q0 (t = 0) to q1 (t = 1) along the shorter arc (q1 is
/// negated when q0·q1 < 0). When the inputs are nearly parallel (cos of the half-angle above
/// 1 − 1e-9) sin θ is too small to divide by, so a normalised lerp is used instead.
Quaternion quat_slerp(const Quaternion& q0, const Quaternion& q1, double t);

}  // namespace toolpose::kinematics
