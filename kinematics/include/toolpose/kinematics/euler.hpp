#pragma once
/// Euler angles in all twelve intrinsic orders, both directions.
///
/// An order is named by its intrinsic axis sequence: `ZYX` means R = Rz(a1)·Ry(a2)·Rx(a3) (yaw,
/// pitch, roll), `XYZ` means R = Rx(a1)·Ry(a2)·Rz(a3), `ZXZ` (the 313 convention) means
/// R = Rz(a1)·Rx(a2)·Rz(a3). All matrices are active rotations acting on column vectors.
///
/// Ranges of the extraction: Tait–Bryan orders (three different axes) give a1, a3 in [−π, π] and
/// a2 in [−π/2, π/2]; proper Euler orders (first axis = last axis) give a1, a3 in [−π, π] and a2 in
/// [0, π]. In gimbal lock (|a2| = π/2, or a2 = 0 or π for proper orders) a3 = 0 and a1 carries the
/// whole remaining rotation.
///
/// Tait–Bryan extraction follows Mike Day ("Euler angles from rotation matrices"): a1 from the
/// two entries of the last row/column that do not involve a3, a2 = atan2(s2, c2) with c2 from the
/// norm of two entries, and a3 from the sin and cos of the a1 just found. Because a3 is solved
/// against the a1 actually chosen, the three angles rebuild the matrix accurately right up to the
/// singularity. Only when c2 falls below Shoemake's epsilon (16·DBL_EPSILON) is the free angle
/// fixed by the gimbal-lock rule. Proper orders use the same idea with Shoemake's epsilon test on
/// s2. Eigen's `eulerAngles` is deliberately not used: its first angle lives in [0, π], so its
/// output jumps near the identity.
///
/// On passive (frame) matrices: some texts, the lecture among them, write the "123" convention with
/// frame-rotation matrices, M(φ, θ, ψ) = R3(ψ)·R2(θ)·R1(φ) where each R_k is the *passive* rotation
/// about axis k, i.e. the transpose of our active one. Then M = Rᵀ with R = Rx(φ)·Ry(θ)·Rz(ψ), our
/// `XYZ` order: M maps coordinates of the fixed frame to the rotated frame, R maps the rotated
/// frame into the fixed one. So the lecture's 123 angles are our XYZ angles, and its matrix is the
/// transpose of ours.

#include <optional>
#include <string_view>

#include <Eigen/Core>

namespace toolpose::kinematics {

enum class EulerOrder { XYZ, XZY, YXZ, YZX, ZXY, ZYX, XYX, XZX, YXY, YZY, ZXZ, ZYZ };

/// Parses "ZYX", "zyx", "XYZ", ... (all twelve). Also accepts the digit names "123", "321", "313"
/// etc. (1 = X, 2 = Y, 3 = Z). Returns nothing for anything else.
std::optional<EulerOrder> parse_euler_order(std::string_view name);

/// "XYZ", "ZYX", ...
std::string_view to_string(EulerOrder order);

/// True for the six proper Euler orders (first axis equals the last).
bool is_proper_euler(EulerOrder order);

/// R = R_{axis1}(a1)·R_{axis2}(a2)·R_{axis3}(a3), angles in radians.
Eigen::Matrix3d euler_to_matrix(EulerOrder order, const Eigen::Vector3d& angles_rad);

/// The angles (radians) of rotation matrix R in `order`, within the ranges and gimbal-lock rule
/// described above. R must be a rotation.
Eigen::Vector3d matrix_to_euler(EulerOrder order, const Eigen::Matrix3d& R);

/// URDF-style fixed-axis roll, pitch, yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll) (radians).
Eigen::Matrix3d rpy_to_matrix(double roll_rad, double pitch_rad, double yaw_rad);

}  // namespace toolpose::kinematics
