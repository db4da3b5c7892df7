#include "toolpose/kinematics/tree.hpp"

#include <array>
#include <map>
#include <stdexcept>

namespace toolpose::kinematics {

namespace {

using FrameIndex = std::map<std::string, int, std::less<>>;

// Every joint named once, its frames named, each child frame the child of one joint: the joint
// of each child frame.
FrameIndex check_joints(const std::vector<JointSpec>& joints) {
  std::map<std::string, int, std::less<>> joint_by_name;
  FrameIndex joint_by_child;
  for (int i = 0; i < static_cast<int>(joints.size()); ++i) {
    const JointSpec& js = joints[i];
    if (js.name.empty()) throw TreeError(i, "name", "joint name is empty");
    if (js.parent.empty()) throw TreeError(i, "parent", "parent frame name is empty");
    if (js.child.empty()) throw TreeError(i, "child", "child frame name is empty");
    if (!joint_by_name.emplace(js.name, i).second) {
      throw TreeError(i, "name", "duplicate joint name '" + js.name + "'");
    }
    if (js.parent == js.child) {
      throw TreeError(i, "child", "frame '" + js.child + "' is its own parent");
    }
    if (auto [it, inserted] = joint_by_child.emplace(js.child, i); !inserted) {
      throw TreeError(
          i, "child",
          "frame '" + js.child + "' already has a parent joint '" + joints[it->second].name + "'");
    }
  }
  if (joints.empty()) throw TreeError(-1, "", "the tree has no joints");
  return joint_by_child;
}

// Roots are parents that are no joint's child; exactly one is allowed.
std::string find_root(const std::vector<JointSpec>& joints, const FrameIndex& joint_by_child) {
  std::string root;
  for (int i = 0; i < static_cast<int>(joints.size()); ++i) {
    const std::string& parent = joints[i].parent;
    if (joint_by_child.count(parent) != 0 || parent == root) continue;
    if (!root.empty()) {
      throw TreeError(i, "parent",
                      "two root frames, '" + root + "' and '" + parent +
                          "': every frame but one must be some joint's child");
    }
    root = parent;
  }
  if (root.empty()) throw TreeError(0, "parent", "no root frame: the joints form a cycle");
  return root;
}

}  // namespace

Model Model::build(const std::vector<JointSpec>& joints) {
  const FrameIndex joint_by_child = check_joints(joints);
  const std::string root = find_root(joints, joint_by_child);
  std::multimap<std::string, int, std::less<>> children;  // parent frame → joint indices
  for (int i = 0; i < static_cast<int>(joints.size()); ++i) children.emplace(joints[i].parent, i);

  Model m;
  m.frame_names_.push_back(root);
  m.parents_.push_back(-1);
  m.joints_.emplace_back();
  m.joint_names_.emplace_back();
  m.value_offsets_.push_back(0);
  m.factor_begin_.push_back(0);

  // Depth-first from the root, children in input order, so parent(i) < i.
  std::vector<std::pair<int, int>> stack;  // (joint index, parent frame index)
  auto push_children = [&](const std::string& frame, int frame_index) {
    auto [lo, hi] = children.equal_range(frame);
    std::vector<int> kids;
    for (auto it = lo; it != hi; ++it) kids.push_back(it->second);
    for (auto it = kids.rbegin(); it != kids.rend(); ++it) stack.emplace_back(*it, frame_index);
  };
  push_children(root, 0);
  while (!stack.empty()) {
    const auto [ji, parent_index] = stack.back();
    stack.pop_back();
    const JointSpec& js = joints[ji];
    const int index = m.frame_count();
    m.frame_names_.push_back(js.child);
    m.parents_.push_back(parent_index);
    m.joints_.push_back(js.joint);
    m.joint_names_.push_back(js.name);
    m.value_offsets_.push_back(m.value_count_);
    m.factor_begin_.push_back(static_cast<int>(m.factors_.size()));
    append_joint_factors(js.joint, m.value_count_, m.factors_);
    m.value_count_ += joint_value_count(js.joint.type);
    push_children(js.child, index);
  }
  m.factor_begin_.push_back(static_cast<int>(m.factors_.size()));
  // Joints not reached from the root hang in a cycle of their own.
  if (m.frame_count() != static_cast<int>(joints.size()) + 1) {
    for (int i = 0; i < static_cast<int>(joints.size()); ++i) {
      if (!m.find_frame(joints[i].child)) {
        throw TreeError(i, "parent",
                        "joint '" + joints[i].name +
                            "' is part of a cycle not connected to root '" + root + "'");
      }
    }
  }
  return m;
}

std::optional<int> Model::find_frame(std::string_view name) const {
  for (int i = 0; i < frame_count(); ++i) {
    if (frame_names_[i] == name) return i;
  }
  return std::nullopt;
}

std::optional<int> Model::find_joint(std::string_view name) const {
  for (int i = 1; i < frame_count(); ++i) {
    if (joint_names_[i] == name) return i;
  }
  return std::nullopt;
}

std::vector<int> leaf_frames(const Model& model) {
  std::vector<bool> parent(model.frame_count(), false);
  for (int i = 1; i < model.frame_count(); ++i) parent[model.parent(i)] = true;
  std::vector<int> leaves;
  for (int i = 0; i < model.frame_count(); ++i) {
    if (!parent[i]) leaves.push_back(i);
  }
  return leaves;
}

void forward_kinematics(const Model& model, std::span<const double> q, State& state) {
  if (static_cast<int>(q.size()) != model.value_count()) {
    throw std::invalid_argument("forward_kinematics: expected " +
                                std::to_string(model.value_count()) + " joint values, got " +
                                std::to_string(q.size()));
  }
  if (static_cast<int>(state.T_root_frame.size()) != model.frame_count()) {
    throw std::invalid_argument("forward_kinematics: state was made for another model");
  }
  std::vector<Transform>& T = state.T_root_frame;
  T[0] = Transform::identity();
  for (int i = 1; i < model.frame_count(); ++i) {
    T[i] = T[model.parent(i)];
    apply(model.factors(i), q.data(), T[i]);
  }
}

Transform relative_pose(const State& state, int reference, int target) {
  return state.T_root_frame[reference].inverse() * state.T_root_frame[target];
}

RelativePath::RelativePath(const Model& model, int reference, int target) {
  const int n = model.frame_count();
  if (reference < 0 || reference >= n || target < 0 || target >= n) {
    throw std::out_of_range("RelativePath: frame index out of range");
  }
  // Depth-first order has parent(i) < i, so stepping the larger index up meets at the common
  // ancestor.
  std::vector<int> up;    // reference, ..., below the ancestor
  std::vector<int> down;  // target, ..., below the ancestor
  int a = reference;
  int b = target;
  while (a != b) {
    if (a > b) {
      up.push_back(a);
      a = model.parent(a);
    } else {
      down.push_back(b);
      b = model.parent(b);
    }
  }
  std::vector<FkFactor> path;
  for (int frame : up) {
    const auto fs = model.factors(frame);
    for (auto it = fs.rbegin(); it != fs.rend(); ++it) path.push_back(inverse(*it));
  }
  for (auto it = down.rbegin(); it != down.rend(); ++it) {
    for (const FkFactor& f : model.factors(*it)) path.push_back(f);
  }
  factors_ = fold_constants(path);
}

namespace {

// A twist seen from a frame T_a_b, given in b: the adjoint ω' = R·ω, v' = R·v + p × ω'.
Twist carried(const Transform& T, const Twist& t) {
  Twist out;
  out.angular = T.R * t.angular;
  out.linear = T.R * t.linear + T.p.cross(out.angular);
  return out;
}

// Walks the factors, T the product so far, and hands each moving factor's twist per unit rate
// of each value — in the reference frame, about its origin — to on_twist(value index, twist).
// A factor F between the prefix A and the rest moves the target by Ad_A(Ḟ·F⁻¹); an inverted
// joint's twist is that of F⁻¹: −Ad_{F⁻¹}(Ḟ·F⁻¹).
template <class OnTwist>
Transform walk(std::span<const FkFactor> factors, const double* q, OnTwist&& on_twist) {
  using Kind = FkFactor::Kind;
  Transform T;
  std::array<Twist, kMaxJointValues> twists;
  for (const FkFactor& f : factors) {
    switch (f.kind) {
      case Kind::constant:
        break;
      case Kind::rotate: {
        Twist t;
        t.angular = f.sign * T.R.col(f.axis);
        t.linear = T.p.cross(t.angular);
        on_twist(f.value, t);
        break;
      }
      case Kind::translate: {
        Twist t;
        t.linear = f.sign * T.R.col(f.axis);
        on_twist(f.value, t);
        break;
      }
      case Kind::joint:
      case Kind::joint_inverse: {
        const int n = joint_value_count(f.joint->type);
        joint_twists(*f.joint, q + f.value, twists.data());
        const Transform F_inverse = joint_transform(*f.joint, q + f.value).inverse();
        for (int k = 0; k < n; ++k) {
          Twist t = twists[k];
          if (f.kind == Kind::joint_inverse) {
            t = carried(F_inverse, t);
            t.angular = -t.angular;
            t.linear = -t.linear;
          }
          on_twist(f.value + k, carried(T, t));
        }
        break;
      }
    }
    apply(f, q, T);
  }
  return T;
}

}  // namespace

Transform RelativePath::jacobian(std::span<const double> q,
                                 Eigen::Matrix<double, 6, Eigen::Dynamic>& J) const {
  J.setZero(6, static_cast<Eigen::Index>(q.size()));
  const Transform T = walk(factors_, q.data(), [&](int value, const Twist& t) {
    J.col(value).head<3>() += t.linear;
    J.col(value).tail<3>() += t.angular;
  });
  // The target origin p moves at ω × p + v under each twist.
  for (Eigen::Index k = 0; k < J.cols(); ++k) {
    const Eigen::Vector3d w = J.col(k).tail<3>();
    J.col(k).head<3>() += w.cross(T.p);
  }
  return T;
}

Transform RelativePath::velocity(std::span<const double> q, std::span<const double> q_rate,
                                 Twist& twist) const {
  twist = {};
  const Transform T = walk(factors_, q.data(), [&](int value, const Twist& t) {
    twist.angular += q_rate[value] * t.angular;
    twist.linear += q_rate[value] * t.linear;
  });
  twist.linear += twist.angular.cross(T.p);
  return T;
}

}  // namespace toolpose::kinematics
