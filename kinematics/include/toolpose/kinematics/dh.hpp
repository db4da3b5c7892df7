#pragma once
/// Denavit–Hartenberg parameters: joint transforms and extraction from joint axis lines.
///
/// Classic: T_{i−1,i} = Rot_z(θ)·Trans_z(d)·Trans_x(a)·Rot_x(α).
/// Modified (Craig): T_{i−1,i} = Rot_x(α)·Trans_x(a)·Rot_z(θ)·Trans_z(d).

#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "toolpose/kinematics/transform.hpp"

namespace toolpose::kinematics {

enum class DhConvention { classic, modified };

struct DhParams {
  double theta_rad = 0;
  double d_mm = 0;
  double a_mm = 0;
  double alpha_rad = 0;
};

/// The parent → child transform of one DH row.
Transform dh_transform(DhConvention convention, const DhParams& p);

/// A joint axis: a line through `point` along `direction` (non-zero, any length).
struct AxisLine {
  Eigen::Vector3d point;
  Eigen::Vector3d direction;
};

/// How the common normal between consecutive axes was found.
enum class DhCase {
  skew,  ///< unique common normal: x̂ᵢ = ±(ẑᵢ₋₁ × ẑᵢ)/|·| with aᵢ > 0
  intersecting,  ///< axes meet (aᵢ = 0): x̂ᵢ = +(ẑᵢ₋₁ × ẑᵢ)/|·|, the sign is a free choice
  parallel,    ///< distinct parallel axes: the normal through oᵢ₋₁ is taken (dᵢ = 0)
  coincident,  ///< the same line: x̂ᵢ = x̂ᵢ₋₁ (θᵢ = 0, aᵢ = 0), dᵢ along the line
};

std::string_view to_string(DhCase c);

struct DhExtraction {
  std::vector<DhParams> joints;   ///< one per axis after the first
  std::vector<Transform> frames;  ///< one per axis, in the coordinates of the input
  std::vector<DhCase> cases;      ///< one per joint
};

/// Tolerance below which |ẑᵢ₋₁ × ẑᵢ| counts as parallel and a distance as zero.
inline constexpr double kDhTolerance = 1e-9;

/// Classic DH parameters from joint axis lines by the lecture's construction. Frame 0 has its
/// origin at axes[0].point, z along axes[0].direction and x = base_x made perpendicular to z. For
/// each following axis: x̂ᵢ = ±normalize(ẑᵢ₋₁ × ẑᵢ) with the sign that makes aᵢ ≥ 0; dᵢ and the foot
/// λ on axis i from triple products of oᵢ₋₁ + dᵢẑᵢ₋₁ + aᵢx̂ᵢ = pᵢ + λẑᵢ; oᵢ = oᵢ₋₁ + dᵢẑᵢ₋₁ + aᵢx̂ᵢ;
/// ŷᵢ = ẑᵢ × x̂ᵢ; αᵢ and θᵢ signed over the full circle with atan2. Degenerate cases as in DhCase.
/// Then frames[i] = frames[i−1]·dh_transform(classic, joints[i−1]).
/// Throws std::invalid_argument for an empty list, a zero direction, or base_x parallel to axis 0.
DhExtraction extract_dh(const std::vector<AxisLine>& axes, const Eigen::Vector3d& base_x);

}  // namespace toolpose::kinematics
