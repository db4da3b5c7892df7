#pragma once
/// The kinematic tree: an immutable model and a preallocated state, forward kinematics as a free
/// function (the layout of Pinocchio's Model/Data).
///
/// Frames are stored in depth-first order with parent indices, parent(i) < i, frame 0 the root.
/// So every frame-to-root transform comes out of one sequential pass:
///   ⁰T_i = ⁰T_parent(i) · parent(i)T_i(q).
/// Frame i > 0 is the child of joint i; the configuration vector q concatenates the joints' values
/// (joint_value_count) in frame order.
///
/// The model keeps each joint's transform as factors (factor.hpp), decided once when it is built,
/// so the common joints — rotations about and translations along a coordinate axis — cost a few
/// multiplications each. RelativePath evaluates the pose of one frame relative to another along
/// the path between them alone.

#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "toolpose/kinematics/factor.hpp"
#include "toolpose/kinematics/joint.hpp"
#include "toolpose/kinematics/transform.hpp"

namespace toolpose::kinematics {

/// One joint as the builder receives it: it connects frame `parent` to frame `child`.
struct JointSpec {
  std::string name;
  std::string parent;
  std::string child;
  Joint joint;
};

/// A tree that cannot be built. `joint_index` is the index into the builder's input of the joint
/// at fault (or −1 for the tree as a whole) and `field` the member it concerns ("name", "parent",
/// "child"), so a file loader can point at the exact place.
class TreeError : public std::invalid_argument {
 public:
  TreeError(int joint_index, std::string field, const std::string& message)
      : std::invalid_argument(message), joint_index_(joint_index), field_(std::move(field)) {}
  int joint_index() const { return joint_index_; }
  const std::string& field() const { return field_; }

 private:
  int joint_index_;
  std::string field_;
};

class Model {
 public:
  /// Builds the tree from joints in any order. Throws TreeError on duplicate joint names, a frame
  /// with two parent joints, a joint whose parent and child coincide, no root or several roots
  /// (a parent that is no joint's child), and cycles.
  static Model build(const std::vector<JointSpec>& joints);

  int frame_count() const { return static_cast<int>(frame_names_.size()); }
  /// Total number of joint values (size of the configuration vector).
  int value_count() const { return value_count_; }

  const std::string& frame_name(int frame) const { return frame_names_[frame]; }
  /// The index of a frame by name, if it exists.
  std::optional<int> find_frame(std::string_view name) const;
  /// Parent frame of frame i (−1 for the root).
  int parent(int frame) const { return parents_[frame]; }

  /// The joint whose child is frame i > 0, its name, and where its values start in q.
  const Joint& joint(int frame) const { return joints_[frame]; }
  const std::string& joint_name(int frame) const { return joint_names_[frame]; }
  int value_offset(int frame) const { return value_offsets_[frame]; }
  /// The frame a joint leads to, by joint name.
  std::optional<int> find_joint(std::string_view name) const;

  /// The factors of T_parent(i)_i(q) for frame i > 0 (none for the root).
  std::span<const FkFactor> factors(int frame) const {
    return std::span(factors_).subspan(factor_begin_[frame],
                                       factor_begin_[frame + 1] - factor_begin_[frame]);
  }

 private:
  std::vector<std::string> frame_names_;
  std::vector<int> parents_;
  std::vector<Joint> joints_;             // joints_[0] unused (root)
  std::vector<std::string> joint_names_;  // joint_names_[0] empty
  std::vector<int> value_offsets_;
  std::vector<FkFactor> factors_;  // all frames' factors, in frame order
  std::vector<int> factor_begin_;  // frame i's are [factor_begin_[i], factor_begin_[i + 1])
  int value_count_ = 0;
};

/// The frames that are no joint's parent (the tree's leaves), in frame order.
std::vector<int> leaf_frames(const Model& model);

/// Per-evaluation data: the frame-to-root transforms ⁰T_i. Sized once for its model.
struct State {
  explicit State(const Model& model) : T_root_frame(model.frame_count()) {}
  std::vector<Transform> T_root_frame;
};

/// Fills state.T_root_frame from the configuration q (model.value_count() values). Does not
/// allocate. Throws std::invalid_argument when q or state do not match the model's sizes.
void forward_kinematics(const Model& model, std::span<const double> q, State& state);

/// The pose of frame `target` relative to frame `reference`: (⁰T_ref)⁻¹ · ⁰T_target.
Transform relative_pose(const State& state, int reference, int target);

/// The pose of one frame relative to another without the rest of the tree: the factors along the
/// path from `reference` up to the frames' common ancestor (inverted) and down to `target`, with
/// neighbouring constants multiplied out once. For the default machine, spindle → tool, that is
/// Rot_z(−C) · Trans_x(X) · Trans_y(Y) · (tool mount): one sin/cos and a few dozen multiplications.
class RelativePath {
 public:
  /// Throws std::out_of_range when a frame index is not in the model.
  RelativePath(const Model& model, int reference, int target);

  /// T_reference_target for the configuration q (model.value_count() values; not checked here —
  /// this is the per-frame path). Does not allocate.
  Transform evaluate(std::span<const double> q) const { return product(factors_, q.data()); }

  std::span<const FkFactor> factors() const { return factors_; }

  /// The geometric Jacobian of this pose at q, written into J (6 × model.value_count(), resized
  /// here once): column k maps the rate of q[k] to the target origin's linear velocity (rows
  /// 0–2, mm/s) and the target's angular velocity (rows 3–5, rad/s), both relative to and in
  /// coordinates of the reference frame. Computed analytically along the path — each moving
  /// factor's twist carried into the reference frame — not by differences. Values off the path
  /// give zero columns. Returns T_reference_target. Does not allocate once J has its size.
  Transform jacobian(std::span<const double> q, Eigen::Matrix<double, 6, Eigen::Dynamic>& J) const;

  /// J(q)·q̇ without forming J: the target origin's linear velocity (mm/s) and angular velocity
  /// (rad/s) relative to the reference frame, in its coordinates. `twist.linear` is the velocity
  /// of the target's origin (not of the point at the reference origin). Returns
  /// T_reference_target. Does not allocate.
  Transform velocity(std::span<const double> q, std::span<const double> q_rate, Twist& twist) const;

 private:
  std::vector<FkFactor> factors_;
};

}  // namespace toolpose::kinematics
