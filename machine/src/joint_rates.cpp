#include "toolpose/machine/joint_rates.hpp"

#include <cmath>
#include <limits>

#include "toolpose/can/frame.hpp"

namespace toolpose::machine {

namespace {
constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
}  // namespace

JointRates::JointRates(const Machine& m, double stale_ms)
    : values_(m.values.size()), stale_ns_(static_cast<std::int64_t>(std::llround(stale_ms * 1e6))) {
  for (std::size_t i = 0; i < m.values.size(); ++i) {
    values_[i].unwrap = m.values[i].angle &&
                        m.model.joint(m.values[i].frame).type == kinematics::JointType::continuous;
  }
}

void JointRates::measured(int index, double rate, std::int64_t t_ns) {
  Value& v = values_[index];
  v.measured_rate = rate;
  v.measured_time_ns = t_ns;
  v.have_measured = true;
}

void JointRates::at_pose(std::int64_t pose_time_ns, std::span<const AxisState> axes,
                         std::span<double> rates) {
  const bool pose_timed = pose_time_ns != can::kNoTimestamp;
  for (std::size_t i = 0; i < values_.size() && i < axes.size() && i < rates.size(); ++i) {
    Value& v = values_[i];
    const AxisState& a = axes[i];
    const bool timed = a.time_ns != can::kNoTimestamp;
    if (!v.have_sample || a.time_ns != v.time_ns || !timed) {
      // A new sample: the rate from it and the one before.
      double rate = kUnknown;
      if (v.have_sample && timed && v.time_ns != can::kNoTimestamp) {
        const std::int64_t dt = a.time_ns - v.time_ns;
        if (dt > 0 && dt <= stale_ns_) {
          double delta = a.value - v.value;
          if (v.unwrap) delta -= 360 * std::floor((delta + 180) / 360);
          rate = delta / (static_cast<double>(dt) * 1e-9);
        }
        v.interval_ns = dt;
      }
      v.rate = rate;
      v.value = a.value;
      v.time_ns = a.time_ns;
      v.have_sample = true;
    }
    double rate = v.rate;
    if (v.measured) {
      rate = v.have_measured ? v.measured_rate : kUnknown;
      if (v.have_measured && pose_timed && v.measured_time_ns != can::kNoTimestamp &&
          pose_time_ns - v.measured_time_ns > stale_ns_) {
        rate = kUnknown;
      }
    } else if (pose_timed && v.time_ns != can::kNoTimestamp) {
      const std::int64_t age = pose_time_ns - v.time_ns;
      if (age > stale_ns_) {
        rate = kUnknown;
      } else if (v.interval_ns > 0 && age > 2 * v.interval_ns) {
        rate = 0;  // stopped: no report for two sampling intervals
      }
    }
    rates[i] = rate;
  }
}

}  // namespace toolpose::machine
