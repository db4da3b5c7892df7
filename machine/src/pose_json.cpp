#include "toolpose/machine/pose_json.hpp"

#include "toolpose/kinematics/angles.hpp"

namespace toolpose::machine {

using nlohmann::ordered_json;
namespace kin = toolpose::kinematics;

ordered_json json_vector(const Eigen::Vector3d& v) {
  return ordered_json::array({json_number(v.x()), json_number(v.y()), json_number(v.z())});
}

ordered_json pose_geometry_json(const Machine& m, const Pose& pose) {
  const kin::Transform& T = pose.T_reference_tool;
  ordered_json j;
  j["machine"] = m.name;
  j["reference_frame"] = m.reference_frame;
  j["tool_frame"] = m.tool_frame;
  j["position"] = json_vector(T.p);
  ordered_json rows = ordered_json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(json_vector(T.R.row(r).transpose()));
  j["rotation_matrix"] = std::move(rows);
  const kin::Quaternion& q = pose.quaternion;
  j["quaternion"] = ordered_json::array(
      {json_number(q.w()), json_number(q.x()), json_number(q.y()), json_number(q.z())});
  j["euler"] = {{"order", std::string(kin::to_string(pose.euler_order))},
                {"angles", json_vector(pose.euler_rad.unaryExpr(&kin::rad_to_deg))}};
  j["axis_angle"] = {{"axis", json_vector(pose.axis_angle.axis)},
                     {"angle", json_number(kin::rad_to_deg(pose.axis_angle.angle_rad))}};
  j["tool_axis"] = json_vector(pose.tool_axis());
  return j;
}

ordered_json fk_pose_json(const Machine& m, const Pose& pose) {
  ordered_json j = pose_geometry_json(m, pose);
  ordered_json joints = ordered_json::object();
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    joints[m.values[i].name] = {{"value", json_number(pose.values[i])},
                                {"unit", m.values[i].unit},
                                {"within_limits", static_cast<bool>(pose.values_in_limits[i])}};
  }
  j["joints"] = std::move(joints);
  j["valid"] = pose.within_limits;
  return j;
}

}  // namespace toolpose::machine
