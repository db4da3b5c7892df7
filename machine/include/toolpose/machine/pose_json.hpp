#pragma once
/// The pose object of contract §4 as JSON.

#include <nlohmann/json.hpp>

#include "toolpose/machine/pose.hpp"

namespace toolpose::machine {

/// A double for JSON output: −0 becomes 0 (nlohmann prints doubles in shortest round-trip form).
inline double json_number(double v) { return v + 0.0; }

/// A 3-vector as a JSON array.
nlohmann::ordered_json json_vector(const Eigen::Vector3d& v);

/// The geometric part of a pose object: machine, frames, position, rotation_matrix, quaternion,
/// euler, axis_angle, tool_axis (units: mm, degrees).
nlohmann::ordered_json pose_geometry_json(const Machine& m, const Pose& pose);

/// The pose object as `toolpose fk` prints it: the geometry, then `joints` with value, unit and
/// within_limits, then `valid`.
nlohmann::ordered_json fk_pose_json(const Machine& m, const Pose& pose);

}  // namespace toolpose::machine
