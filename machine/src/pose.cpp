#include "toolpose/machine/pose.hpp"

#include <cmath>

#include "toolpose/kinematics/angles.hpp"

namespace toolpose::machine {

PoseSolver::PoseSolver(const Machine& machine) : PoseSolver(machine, default_frames(machine)) {}

namespace {
FramePair checked(const Machine& m, FramePair frames) {
  if (frames.reference < 0 || frames.tool < 0) require_frames(m);
  return frames;
}
}  // namespace

PoseSolver::PoseSolver(const Machine& machine, FramePair frames)
    : machine_(machine),
      frames_(checked(machine, frames)),
      path_(machine.model, frames_.reference, frames_.tool),
      q_(machine.model.value_count()),
      q_rate_(machine.model.value_count()),
      J_q_(6, machine.model.value_count()) {
  set_tool_configuration(machine_, nullptr, q_);  // tool 0 until set_tool says otherwise
}

void PoseSolver::set_tool(const Tool* tool) {
  set_tool_configuration(machine_, tool, q_);
}

void PoseSolver::solve(std::span<const double> values, kinematics::EulerOrder order, Pose& pose) {
  to_configuration(machine_, values, q_);
  complete_pose(machine_, frames_, values, path_.evaluate(q_), order, pose);
  pose.velocity.reset();
}

void PoseSolver::solve(std::span<const double> values, std::span<const double> rates,
                       kinematics::EulerOrder order, Pose& pose) {
  to_configuration(machine_, values, q_);
  to_configuration_rates(machine_, rates, q_rate_);
  kinematics::Twist twist;
  complete_pose(machine_, frames_, values, path_.velocity(q_, q_rate_, twist), order, pose);
  // Only the path's values enter the twist: a NaN rate elsewhere does not matter.
  if (twist.linear.allFinite() && twist.angular.allFinite()) {
    pose.velocity = pose_velocity(twist);
  } else {
    pose.velocity.reset();
  }
}

kinematics::Transform PoseSolver::jacobian(std::span<const double> values,
                                           Eigen::Matrix<double, 6, Eigen::Dynamic>& J) {
  to_configuration(machine_, values, q_);
  const kinematics::Transform T = path_.jacobian(q_, J_q_);
  // A mimic joint moves with its master: its column adds to the master's.
  for (const Mimic& mimic : machine_.mimics) {
    J_q_.col(mimic.master_q_index) += mimic.multiplier * J_q_.col(mimic.q_index);
    J_q_.col(mimic.q_index).setZero();
  }
  J.resize(6, static_cast<Eigen::Index>(machine_.values.size()));
  for (std::size_t i = 0; i < machine_.values.size(); ++i) {
    const JointValue& v = machine_.values[i];
    Eigen::Matrix<double, 6, 1> column = J_q_.col(v.q_index);
    if (v.angle) column *= kinematics::deg_to_rad(1.0);  // per deg/s
    column.tail<3>() *= kinematics::rad_to_deg(1.0);     // deg/s
    J.col(static_cast<Eigen::Index>(i)) = column;
  }
  return T;
}

PoseVelocity pose_velocity(const kinematics::Twist& twist) {
  PoseVelocity v;
  v.linear_mm_s = twist.linear;
  v.angular_deg_s = twist.angular * kinematics::rad_to_deg(1.0);
  v.feed_mm_min = twist.linear.norm() * 60;
  return v;
}

void complete_pose(const Machine& machine, FramePair frames, std::span<const double> values,
                   const kinematics::Transform& T_reference_tool, kinematics::EulerOrder order,
                   Pose& pose) {
  pose.frames = frames;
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
