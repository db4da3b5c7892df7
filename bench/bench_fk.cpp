// Forward kinematics against Orocos KDL on the same kinematics (docs/performance.md, comparison 1).
//
// The default machine's tool pose relative to the spindle:
//   toolpose   forward_kinematics over the tree + relative_pose(spindle, tool)
//   KDL tree   TreeFkSolverPos_recursive for spindle and for tool, then spindle.Inverse() * tool
//   KDL chain  ChainFkSolverPos_recursive on Tree::getChain("spindle", "tool")
// and a 6R arm given by classic DH parameters against KDL's chain solver built with Frame::DH.
//
// The KDL models are built from the loaded toolpose machines the way kdl_parser builds them from a
// URDF (joint at the origin's point, axis rotated into the parent frame, segment tip at q = 0), so
// both sides compute the same kinematics. Before any timing every pair is compared on many random
// configurations; a difference above 1e-9 aborts the program.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/tree.hpp>
#include <kdl/treefksolverpos_recursive.hpp>

#include "toolpose/kinematics/tree.hpp"
#include "toolpose/machine/machine_file.hpp"
#include "toolpose/machine/pose.hpp"

namespace {

namespace kin = toolpose::kinematics;
namespace mach = toolpose::machine;

constexpr double kTolerance = 1e-9;

KDL::Frame to_kdl(const kin::Transform& T) {
  const auto& R = T.R;
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    KDL::Vector(T.p.x(), T.p.y(), T.p.z()));
}

/// The KDL segment for frame i > 0 of the model (T_parent_child(q) = origin · motion(q) · tip).
KDL::Segment to_kdl_segment(const kin::Model& model, int i) {
  const kin::Joint& j = model.joint(i);
  const std::string& name = model.joint_name(i);
  const KDL::Frame at_zero = to_kdl(j.has_tip ? j.origin * j.tip : j.origin);
  const Eigen::Vector3d axis = j.origin.R * j.axis;
  const KDL::Vector origin(j.origin.p.x(), j.origin.p.y(), j.origin.p.z());
  const KDL::Vector kdl_axis(axis.x(), axis.y(), axis.z());
  switch (j.type) {
    case kin::JointType::fixed:
      return KDL::Segment(model.frame_name(i), KDL::Joint(name, KDL::Joint::None), at_zero);
    case kin::JointType::revolute:
    case kin::JointType::continuous:
      return KDL::Segment(model.frame_name(i),
                          KDL::Joint(name, origin, kdl_axis, KDL::Joint::RotAxis), at_zero);
    case kin::JointType::prismatic:
      return KDL::Segment(model.frame_name(i),
                          KDL::Joint(name, origin, kdl_axis, KDL::Joint::TransAxis), at_zero);
    default:
      break;
  }
  std::fprintf(stderr, "bench_fk: joint %s: type not mapped to KDL\n", name.c_str());
  std::exit(2);
}

KDL::Tree to_kdl_tree(const kin::Model& model) {
  KDL::Tree tree(model.frame_name(0));
  for (int i = 1; i < model.frame_count(); ++i) {
    if (!tree.addSegment(to_kdl_segment(model, i), model.frame_name(model.parent(i)))) {
      std::fprintf(stderr, "bench_fk: KDL refused segment %s\n", model.frame_name(i).c_str());
      std::exit(2);
    }
  }
  return tree;
}

/// For each KDL joint index, the index into toolpose's configuration vector (joints by name).
std::vector<int> kdl_to_toolpose(const kin::Model& model, const std::vector<std::string>& names) {
  std::vector<int> map;
  for (const auto& n : names) {
    const auto frame = model.find_joint(n);
    if (!frame) {
      std::fprintf(stderr, "bench_fk: KDL joint %s not in the model\n", n.c_str());
      std::exit(2);
    }
    map.push_back(model.value_offset(*frame));
  }
  return map;
}

std::vector<std::string> tree_joint_names(const KDL::Tree& tree) {
  std::vector<std::string> names(tree.getNrOfJoints());
  for (const auto& [name, element] : tree.getSegments()) {
    const KDL::Segment& s = GetTreeElementSegment(element);
    if (s.getJoint().getType() != KDL::Joint::None)
      names[GetTreeElementQNr(element)] = s.getJoint().getName();
  }
  return names;
}

std::vector<std::string> chain_joint_names(const KDL::Chain& chain) {
  std::vector<std::string> names;
  for (const auto& s : chain.segments) {
    if (s.getJoint().getType() != KDL::Joint::None) names.push_back(s.getJoint().getName());
  }
  return names;
}

/// Configurations in KDL's joint order (map from kdl_to_toolpose).
std::vector<KDL::JntArray> to_kdl(const std::vector<std::vector<double>>& qs,
                                  const std::vector<int>& map) {
  std::vector<KDL::JntArray> out;
  for (const auto& q : qs) {
    KDL::JntArray a(static_cast<unsigned>(map.size()));
    for (unsigned k = 0; k < a.rows(); ++k) a(k) = q[map[k]];
    out.push_back(a);
  }
  return out;
}

double difference(const kin::Transform& a, const KDL::Frame& b) {
  double worst = 0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(a.R(r, c) - b.M(r, c)));
    worst = std::max(worst, std::abs(a.p(r) - b.p(r)));
  }
  return worst;
}

void check(const char* what, double diff) {
  if (!(diff <= kTolerance)) {
    std::fprintf(stderr, "bench_fk: %s differs from toolpose by %g (> %g)\n", what, diff,
                 kTolerance);
    std::exit(1);
  }
}

/// Random configurations within ±range per value (rad for angles, mm for offsets).
std::vector<std::vector<double>> configurations(int count, int size, double range) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-range, range);
  std::vector<std::vector<double>> qs(count, std::vector<double>(size));
  for (auto& q : qs)
    for (auto& v : q) v = u(rng);
  return qs;
}

constexpr int kConfigurations = 1024;  // cycled through while timing, so nothing is constant

/// toolpose's per-pose evaluation, reference → tool, over the prepared configurations.
void time_relative_path(benchmark::State& bs, const mach::Machine& m,
                        const std::vector<std::vector<double>>& qs) {
  const kin::RelativePath path(m.model, m.reference_index, m.tool_index);
  std::size_t k = 0;
  for (auto _ : bs) {
    kin::Transform T = path.evaluate(qs[k++ % kConfigurations]);
    benchmark::DoNotOptimize(T);
  }
}

/// KDL's chain solver over the same configurations in its joint order.
void time_kdl_chain(benchmark::State& bs, const KDL::Chain& chain,
                    const std::vector<KDL::JntArray>& qs) {
  KDL::ChainFkSolverPos_recursive fk(chain);
  std::size_t k = 0;
  for (auto _ : bs) {
    KDL::Frame T;
    fk.JntToCart(qs[k++ % kConfigurations], T);
    benchmark::DoNotOptimize(T);
  }
}

// ---- the default machine: tool relative to spindle ----

struct MillTurn {
  const mach::Machine& machine = mach::default_machine();
  const kin::Model& model = machine.model;
  KDL::Tree tree = to_kdl_tree(model);
  KDL::Chain chain;
  std::vector<std::vector<double>> qs = configurations(kConfigurations, model.value_count(), 3.0);
  std::vector<KDL::JntArray> tree_qs, chain_qs;  // the same configurations in KDL's joint order
  std::string reference = machine.reference_frame, tool = machine.tool_frame;

  MillTurn() {
    if (!tree.getChain(reference, tool, chain)) {
      std::fprintf(stderr, "bench_fk: KDL has no chain %s → %s\n", reference.c_str(), tool.c_str());
      std::exit(2);
    }
    tree_qs = to_kdl(qs, kdl_to_toolpose(model, tree_joint_names(tree)));
    chain_qs = to_kdl(qs, kdl_to_toolpose(model, chain_joint_names(chain)));
    verify();
  }

  void verify() {
    kin::State state(model);
    KDL::TreeFkSolverPos_recursive tree_fk(tree);
    KDL::ChainFkSolverPos_recursive chain_fk(chain);
    const kin::RelativePath path(model, machine.reference_index, machine.tool_index);
    for (int k = 0; k < kConfigurations; ++k) {
      kin::forward_kinematics(model, qs[k], state);
      const kin::Transform T =
          kin::relative_pose(state, machine.reference_index, machine.tool_index);
      check("toolpose RelativePath (mill-turn)", difference(path.evaluate(qs[k]), to_kdl(T)));
      KDL::Frame ref, tip, T_chain;
      tree_fk.JntToCart(tree_qs[k], ref, reference);
      tree_fk.JntToCart(tree_qs[k], tip, tool);
      chain_fk.JntToCart(chain_qs[k], T_chain);
      check("KDL tree solver (mill-turn)", difference(T, ref.Inverse() * tip));
      check("KDL chain solver (mill-turn)", difference(T, T_chain));
    }
  }
};

const MillTurn& mill_turn() {
  static const MillTurn m;
  return m;
}

/// What PoseSolver computes per pose: the spindle → tool path alone.
void BM_MillTurn_Toolpose(benchmark::State& bs) {
  time_relative_path(bs, mill_turn().machine, mill_turn().qs);
}
BENCHMARK(BM_MillTurn_Toolpose);

/// Every frame of the tree, then (⁰T_spindle)⁻¹ · ⁰T_tool — the same work KDL's tree solver does.
void BM_MillTurn_ToolposeTree(benchmark::State& bs) {
  const MillTurn& m = mill_turn();
  kin::State state(m.model);
  std::size_t k = 0;
  for (auto _ : bs) {
    kin::forward_kinematics(m.model, m.qs[k++ % kConfigurations], state);
    kin::Transform T = kin::relative_pose(state, m.machine.reference_index, m.machine.tool_index);
    benchmark::DoNotOptimize(T);
  }
}
BENCHMARK(BM_MillTurn_ToolposeTree);

void BM_MillTurn_KdlTree(benchmark::State& bs) {
  const MillTurn& m = mill_turn();
  KDL::TreeFkSolverPos_recursive fk(m.tree);
  std::size_t k = 0;
  for (auto _ : bs) {
    const KDL::JntArray& q = m.tree_qs[k++ % kConfigurations];
    KDL::Frame ref, tip;
    fk.JntToCart(q, ref, m.reference);
    fk.JntToCart(q, tip, m.tool);
    KDL::Frame T = ref.Inverse() * tip;
    benchmark::DoNotOptimize(T);
  }
}
BENCHMARK(BM_MillTurn_KdlTree);

void BM_MillTurn_KdlChain(benchmark::State& bs) {
  time_kdl_chain(bs, mill_turn().chain, mill_turn().chain_qs);
}
BENCHMARK(BM_MillTurn_KdlChain);

/// The whole pose as the service publishes it: FK plus quaternion, Euler angles, axis–angle,
/// limits.
void BM_MillTurn_ToolposeFullPose(benchmark::State& bs) {
  const MillTurn& m = mill_turn();
  mach::PoseSolver solver(m.machine);
  mach::Pose pose;
  const auto values =
      configurations(kConfigurations, static_cast<int>(m.machine.values.size()), 100.0);
  std::size_t k = 0;
  for (auto _ : bs) {
    solver.solve(values[k++ % kConfigurations], kin::EulerOrder::ZYX, pose);
    benchmark::DoNotOptimize(pose);
  }
}
BENCHMARK(BM_MillTurn_ToolposeFullPose);

/// The same with the velocity, as the data path computes every pose: J·q̇ in the same pass.
void BM_MillTurn_ToolposeFullPoseWithVelocity(benchmark::State& bs) {
  const MillTurn& m = mill_turn();
  mach::PoseSolver solver(m.machine);
  mach::Pose pose;
  const auto values =
      configurations(kConfigurations, static_cast<int>(m.machine.values.size()), 100.0);
  const auto rates =
      configurations(kConfigurations, static_cast<int>(m.machine.values.size()), 1000.0);
  std::size_t k = 0;
  for (auto _ : bs) {
    solver.solve(values[k % kConfigurations], rates[k % kConfigurations], kin::EulerOrder::ZYX,
                 pose);
    ++k;
    benchmark::DoNotOptimize(pose);
  }
}
BENCHMARK(BM_MillTurn_ToolposeFullPoseWithVelocity);

/// The path's pose and velocity alone (what the velocity adds to BM_MillTurn_Toolpose).
void BM_MillTurn_ToolposeVelocity(benchmark::State& bs) {
  const MillTurn& m = mill_turn();
  const kin::RelativePath path(m.model, m.machine.reference_index, m.machine.tool_index);
  const auto qs = configurations(kConfigurations, m.model.value_count(), 3.0);
  std::size_t k = 0;
  kin::Twist twist;
  for (auto _ : bs) {
    const std::size_t i = k++ % kConfigurations;
    const kin::Transform T = path.velocity(qs[i], qs[(i + 1) % kConfigurations], twist);
    benchmark::DoNotOptimize(T);
    benchmark::DoNotOptimize(twist);
  }
}
BENCHMARK(BM_MillTurn_ToolposeVelocity);

// ---- a 6R arm by classic DH parameters ----

struct Arm6R {
  mach::Machine machine =
      mach::load_machine_file(TOOLPOSE_SOURCE_DIR "/examples/machines/arm-6r-dh.json");
  const kin::Model& model = machine.model;
  KDL::Chain chain;
  std::vector<std::vector<double>> qs = configurations(kConfigurations, model.value_count(), 3.0);
  std::vector<KDL::JntArray> chain_qs;

  Arm6R() {
    // KDL's own DH construction: Segment(RotZ, Frame::DH(a, α, d, θ)) = Rot_z(q)·DH(θ, d, a, α).
    constexpr double deg = M_PI / 180;
    for (const auto& j : machine.joints) {
      if (!j.dh_convention || *j.dh_convention != kin::DhConvention::classic) {
        std::fprintf(stderr, "bench_fk: %s is not a classic DH joint\n", j.name.c_str());
        std::exit(2);
      }
      chain.addSegment(KDL::Segment(
          j.child, KDL::Joint(j.name, KDL::Joint::RotZ),
          KDL::Frame::DH(j.dh.a_mm, j.dh.alpha_deg * deg, j.dh.d_mm, j.dh.theta_deg * deg)));
    }
    chain_qs = to_kdl(qs, kdl_to_toolpose(model, chain_joint_names(chain)));
    verify();
  }

  void verify() {
    kin::State state(model);
    KDL::ChainFkSolverPos_recursive fk(chain);
    const kin::RelativePath path(model, machine.reference_index, machine.tool_index);
    for (int k = 0; k < kConfigurations; ++k) {
      kin::forward_kinematics(model, qs[k], state);
      KDL::Frame T;
      fk.JntToCart(chain_qs[k], T);
      check("toolpose RelativePath (6R DH)", difference(path.evaluate(qs[k]), T));
      check("KDL chain solver (6R DH)",
            difference(kin::relative_pose(state, machine.reference_index, machine.tool_index), T));
    }
  }
};

const Arm6R& arm() {
  static const Arm6R a;
  return a;
}

void BM_Arm6R_Toolpose(benchmark::State& bs) {
  time_relative_path(bs, arm().machine, arm().qs);
}
BENCHMARK(BM_Arm6R_Toolpose);

void BM_Arm6R_KdlChain(benchmark::State& bs) {
  time_kdl_chain(bs, arm().chain, arm().chain_qs);
}
BENCHMARK(BM_Arm6R_KdlChain);

/// The 6 × 6 geometric Jacobian of the arm: toolpose's along the path against KDL's chain solver
/// (both at the tool point, in base coordinates).
void BM_Arm6R_ToolposeJacobian(benchmark::State& bs) {
  const Arm6R& a = arm();
  const kin::RelativePath path(a.model, a.machine.reference_index, a.machine.tool_index);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, a.model.value_count());
  std::size_t k = 0;
  for (auto _ : bs) {
    const kin::Transform T = path.jacobian(a.qs[k++ % kConfigurations], J);
    benchmark::DoNotOptimize(T);
    benchmark::DoNotOptimize(J.data());
  }
}
BENCHMARK(BM_Arm6R_ToolposeJacobian);

void BM_Arm6R_KdlJacobian(benchmark::State& bs) {
  const Arm6R& a = arm();
  KDL::ChainJntToJacSolver solver(a.chain);
  KDL::Jacobian J(a.chain.getNrOfJoints());
  std::size_t k = 0;
  for (auto _ : bs) {
    solver.JntToJac(a.chain_qs[k++ % kConfigurations], J);
    benchmark::DoNotOptimize(J.data.data());
  }
}
BENCHMARK(BM_Arm6R_KdlJacobian);

}  // namespace

int main(int argc, char** argv) {
  // Equality first: nothing is timed unless both sides agree.
  mill_turn();
  arm();
  std::fprintf(stderr, "bench_fk: toolpose and KDL agree to %g on %d configurations per model\n",
               kTolerance, kConfigurations);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
