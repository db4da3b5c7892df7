#include "toolpose/service/history.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace toolpose::service {

static_assert(sizeof(machine::DriveSample) == 24, "docs/interface.md states the history's size");

namespace {
constexpr std::size_t kGeometry = 18;  // position, rotation, linear and angular velocity
static_assert(PoseHistory::kFixedWords == 2 + kGeometry);
}  // namespace

PoseHistory::PoseHistory(std::size_t capacity, std::size_t axis_count, std::size_t drive_count,
                         bool tools)
    : capacity_(capacity),
      axes_(axis_count),
      times_(2 * capacity),
      geometry_(kGeometry * capacity),
      values_(capacity * axis_count),
      rates_(capacity * axis_count),
      samples_(capacity * axis_count),
      drive_count_(drive_count),
      drives_(capacity * drive_count),
      tools_(tools ? capacity : 0) {
  if (capacity == 0) throw std::invalid_argument("history capacity must be at least 1");
}

void PoseHistory::push(std::uint64_t sequence, std::int64_t time_ns, std::int64_t skew_ns,
                       const kinematics::Transform& T,
                       const std::optional<machine::PoseVelocity>& velocity,
                       std::span<const double> values, std::span<const double> rates,
                       std::span<const std::int64_t> sample_times_ns,
                       std::span<const machine::DriveSample> drives, std::int32_t tool_number) {
  const std::size_t slot = sequence % capacity_;
  times_[2 * slot] = time_ns;
  times_[2 * slot + 1] = skew_ns;
  double* g = geometry_.data() + kGeometry * slot;
  for (int k = 0; k < 3; ++k) g[k] = T.p[k];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) g[3 + 3 * r + c] = T.R(r, c);
  }
  for (int k = 0; k < 3; ++k) {  // NaN: no velocity
    g[12 + k] = velocity ? velocity->linear_mm_s[k] : std::numeric_limits<double>::quiet_NaN();
    g[15 + k] = velocity ? velocity->angular_deg_s[k] : 0;
  }
  std::copy(values.begin(), values.end(),
            values_.begin() + static_cast<std::ptrdiff_t>(slot * axes_));
  std::copy(rates.begin(), rates.end(), rates_.begin() + static_cast<std::ptrdiff_t>(slot * axes_));
  std::copy(sample_times_ns.begin(), sample_times_ns.end(),
            samples_.begin() + static_cast<std::ptrdiff_t>(slot * axes_));
  if (drives.size() == drive_count_) {
    std::copy(drives.begin(), drives.end(),
              drives_.begin() + static_cast<std::ptrdiff_t>(slot * drive_count_));
  }
  if (!tools_.empty()) tools_[slot] = tool_number;
  last_ = sequence;
  count_ = std::min(count_ + 1, capacity_);
}

void PoseHistory::copy(std::uint64_t sequence, Record& out) const {
  const std::size_t slot = sequence % capacity_;
  out.sequence = sequence;
  out.time_ns = times_[2 * slot];
  out.skew_ns = times_[2 * slot + 1];
  const double* g = geometry_.data() + kGeometry * slot;
  for (int k = 0; k < 3; ++k) out.T_reference_tool.p[k] = g[k];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.T_reference_tool.R(r, c) = g[3 + 3 * r + c];
  }
  if (std::isnan(g[12])) {
    out.velocity.reset();
  } else {
    out.velocity = machine::make_velocity(Eigen::Vector3d(g[12], g[13], g[14]),
                                          Eigen::Vector3d(g[15], g[16], g[17]));
  }
  const auto begin = static_cast<std::ptrdiff_t>(slot * axes_);
  out.values.assign(values_.begin() + begin,
                    values_.begin() + begin + static_cast<std::ptrdiff_t>(axes_));
  out.rates.assign(rates_.begin() + begin,
                   rates_.begin() + begin + static_cast<std::ptrdiff_t>(axes_));
  out.sample_times_ns.assign(samples_.begin() + begin,
                             samples_.begin() + begin + static_cast<std::ptrdiff_t>(axes_));
  const auto d = static_cast<std::ptrdiff_t>(slot * drive_count_);
  out.drives.assign(drives_.begin() + d,
                    drives_.begin() + d + static_cast<std::ptrdiff_t>(drive_count_));
  out.tool_number = tools_.empty() ? 0 : tools_[slot];
}

std::size_t PoseHistory::memory_bytes() const {
  return times_.size() * sizeof(std::int64_t) + geometry_.size() * sizeof(double) +
         values_.size() * sizeof(double) + rates_.size() * sizeof(double) +
         samples_.size() * sizeof(std::int64_t) + drives_.size() * sizeof(machine::DriveSample) +
         tools_.size() * sizeof(std::int32_t);
}

}  // namespace toolpose::service
