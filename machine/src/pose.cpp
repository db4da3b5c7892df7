#include "toolpose/machine/pose.hpp"

namespace toolpose::machine {

PoseSolver::PoseSolver(const Machine& machine)
    : machine_(machine),
      path_(machine.model, machine.reference_index, machine.tool_index),
      q_(machine.model.value_count()) {}

void PoseSolver::solve(std::span<const double> values, kinematics::EulerOrder order, Pose& pose) {
  to_configuration(machine_, values, q_);
  complete_pose(machine_, values, path_.evaluate(q_), order, pose);
}

void complete_pose(const Machine& machine, std::span<const double> values,
                   const kinematics::Transform& T_reference_tool, kinematics::EulerOrder order,
                   Pose& pose) {
  pose.T_reference_tool = T_reference_tool;
  const Eigen::Matrix3d& R = pose.T_reference_tool.R;
  pose.quaternion = kinematics::quat_from_matrix(R);
  pose.euler_order = order;
  pose.euler_rad = kinematics::matrix_to_euler(order, R);
  pose.axis_angle = kinematics::axis_angle_from_quat(pose.quaternion);
  pose.values.assign(values.begin(), values.end());
  pose.values_in_limits.resize(values.size());
  pose.within_limits = true;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const bool ok = within_limits(machine.values[i], values[i]);
    pose.values_in_limits[i] = ok;
    pose.within_limits = pose.within_limits && ok;
  }
}

}  // namespace toolpose::machine
