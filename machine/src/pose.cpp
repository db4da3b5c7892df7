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

PoseSolver::TipEnd PoseSolver::tip_end(const Machine& m, FramePair frames) {
  if (!m.tools) return TipEnd::none;
  const int tip = *m.model.find_frame(m.tools->tip_frame);
  const bool tool = frames.tool == tip, reference = frames.reference == tip;
  return tool && reference ? TipEnd::both
         : tool            ? TipEnd::tool
         : reference       ? TipEnd::reference
                           : TipEnd::none;
}

FramePair PoseSolver::path_frames(const Machine& m, FramePair frames) {
  if (tip_end(m, frames) == TipEnd::none) return frames;
  // The tip is a leaf whose joint is fixed at the mount: the path to it is the path to the mount.
  const int tip = *m.model.find_frame(m.tools->tip_frame);
  const int mount = m.model.parent(tip);
  if (frames.tool == tip) frames.tool = mount;
  if (frames.reference == tip) frames.reference = mount;
  return frames;
}

PoseSolver::PoseSolver(const Machine& machine, FramePair frames)
    : machine_(machine),
      frames_(checked(machine, frames)),
      tip_end_(tip_end(machine, frames_)),
      path_(machine.model, path_frames(machine, frames_).reference,
            path_frames(machine, frames_).tool),
      q_(machine.model.value_count()),
      q_rate_(machine.model.value_count()),
      J_q_(6, machine.model.value_count()) {}

void PoseSolver::set_tool(const Tool* tool) {
  T_tool_ = tool ? tool->T_mount_tip : kinematics::Transform::identity();
  tool_rotates_ = tool && tool->rotates;
}

kinematics::Transform PoseSolver::with_tip(const kinematics::Transform& T) const {
  switch (tip_end_) {
    case TipEnd::none:
      break;
    case TipEnd::tool:  // ref → mount → tip
      if (!tool_rotates_) return {T.R, T.p + T.R * T_tool_.p};
      return T * T_tool_;
    case TipEnd::reference:  // tip → mount → tool
      return T_tool_.inverse() * T;
    case TipEnd::both:
      return kinematics::Transform::identity();
  }
  return T;
}

// The path's twist (of the mount, or relative to it) as the tip's: a point carried r further
// moves at v + ω × r; seen from the tip instead of the mount, the same vectors in tip axes.
void PoseSolver::shift_twist(const kinematics::Transform& T_path, kinematics::Twist& twist) const {
  switch (tip_end_) {
    case TipEnd::none:
      break;
    case TipEnd::tool:
      twist.linear += twist.angular.cross(T_path.R * T_tool_.p);
      break;
    case TipEnd::reference:
      if (tool_rotates_) {
        twist.linear = T_tool_.R.transpose() * twist.linear;
        twist.angular = T_tool_.R.transpose() * twist.angular;
      }
      break;
    case TipEnd::both:
      twist = {};
      break;
  }
}

void PoseSolver::solve(std::span<const double> values, kinematics::EulerOrder order, Pose& pose) {
  to_configuration(machine_, values, q_);
  complete_pose(machine_, frames_, values, with_tip(path_.evaluate(q_)), order, pose);
  pose.velocity.reset();
}

void PoseSolver::solve(std::span<const double> values, std::span<const double> rates,
                       kinematics::EulerOrder order, Pose& pose) {
  to_configuration(machine_, values, q_);
  to_configuration_rates(machine_, rates, q_rate_);
  kinematics::Twist twist;
  const kinematics::Transform T_path = path_.velocity(q_, q_rate_, twist);
  shift_twist(T_path, twist);
  complete_pose(machine_, frames_, values, with_tip(T_path), order, pose);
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
  const kinematics::Transform T_path = path_.jacobian(q_, J_q_);
  for (Eigen::Index k = 0; tip_end_ != TipEnd::none && k < J_q_.cols(); ++k) {
    // Each column is a twist: shifted to the tip.
    kinematics::Twist t{J_q_.col(k).tail<3>(), J_q_.col(k).head<3>()};
    shift_twist(T_path, t);
    J_q_.col(k).head<3>() = t.linear;
    J_q_.col(k).tail<3>() = t.angular;
  }
  const kinematics::Transform T = with_tip(T_path);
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

PoseVelocity make_velocity(const Eigen::Vector3d& linear_mm_s,
                           const Eigen::Vector3d& angular_deg_s) {
  PoseVelocity v;
  v.linear_mm_s = linear_mm_s;
  v.angular_deg_s = angular_deg_s;
  v.feed_mm_min = linear_mm_s.norm() * 60;  // mm/s to mm/min
  return v;
}

PoseVelocity pose_velocity(const kinematics::Twist& twist) {
  return make_velocity(twist.linear, twist.angular * kinematics::rad_to_deg(1.0));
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
