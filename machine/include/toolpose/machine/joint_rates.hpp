#pragma once
/// Joint rates for the velocity of a pose (docs/interface.md, "Velocity and feed"), in interface
/// units per second (mm/s, deg/s), NaN while unknown.
///
/// A value's rate comes from its mapped velocity signal when the machine has one (the last
/// measured value; unknown once older than the stale time), else from its last two samples:
/// (v₁ − v₀)/(t₁ − t₀), a continuous joint's difference unwrapped into [−180, 180) so that
/// 359° → 1° is +2°. Unknown until there are two samples, when the gap between them is longer
/// than the stale time, when a sample has no time, and while the value is stale. A value that
/// has not reported for more than twice its last sampling interval (but is not stale yet) has
/// stopped: drives that send on change say nothing while they stand, so its rate is 0.

#include <cstdint>
#include <span>
#include <vector>

#include "toolpose/machine/machine.hpp"
#include "toolpose/machine/pose_assembler.hpp"

namespace toolpose::machine {

class JointRates {
 public:
  JointRates(const Machine& m, double stale_ms);

  /// A measured rate (a velocity signal's sample) of value `index` at `t_ns`.
  void measured(int index, double rate, std::int64_t t_ns);

  /// The rates at a pose formed at `pose_time_ns` from these axis states (one per value), into
  /// `rates` (as many). Allocates nothing.
  void at_pose(std::int64_t pose_time_ns, std::span<const AxisState> axes, std::span<double> rates);

  /// Value `index` takes its rate from a velocity signal (measured()), not from its samples.
  void set_measured(int index) { values_[index].measured = true; }

 private:
  struct Value {
    bool unwrap = false;    // continuous joint: differences wrap at ±180
    bool measured = false;  // from a velocity signal
    bool have_sample = false;
    double value = 0;
    std::int64_t time_ns = 0;
    std::int64_t interval_ns = 0;  // between the last two samples
    double rate = 0;               // from the last two samples (NaN unknown)
    double measured_rate = 0;
    std::int64_t measured_time_ns = 0;
    bool have_measured = false;
  };
  std::vector<Value> values_;
  std::int64_t stale_ns_;
};

}  // namespace toolpose::machine
