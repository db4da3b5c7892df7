#pragma once
/// The pose history: a ring buffer of the last N poses, stored compactly and rendered on request.
/// Each pose keeps its time and skew, the reference → tool transform and velocity the data path
/// computed (position, rotation matrix, linear and angular velocity: the kinematics run once per
/// pose), and per axis its value, rate and sample time, and on a CANopen machine per node its
/// drive state (24 bytes), and on a machine with tools its tool number (4 bytes): 8 · (20 + 3 ·
/// axes) + 24 · nodes + 4 · tools bytes — 100000 poses of a 3-axis machine take 23.2 MB (30.4 MB
/// with three CANopen drives, 23.6 MB with tools). memory_bytes() and /metrics'
/// toolpose_history_bytes report exactly this.

#include <cstdint>
#include <span>
#include <vector>

#include "toolpose/kinematics/transform.hpp"
#include "toolpose/machine/drive_monitor.hpp"
#include "toolpose/machine/pose.hpp"

namespace toolpose::service {

class PoseHistory {
 public:
  /// `drive_count`: the CANopen nodes whose state each pose keeps (0 for other machines).
  /// `tools`: each pose keeps its tool number (a machine with tools).
  PoseHistory(std::size_t capacity, std::size_t axis_count, std::size_t drive_count = 0,
              bool tools = false);

  /// Appends a pose. Sequences must be consecutive (each one more than the last). `drives` has
  /// drive_count entries (or none, which keeps default states).
  void push(std::uint64_t sequence, std::int64_t time_ns, std::int64_t skew_ns,
            const kinematics::Transform& T_reference_tool,
            const std::optional<machine::PoseVelocity>& velocity, std::span<const double> values,
            std::span<const double> rates, std::span<const std::int64_t> sample_times_ns,
            std::span<const machine::DriveSample> drives = {}, std::int32_t tool_number = 0);

  /// Bytes per pose: 8 · (kFixedWords + 3 · axes) + sizeof(DriveSample) · drives (+ 4 with
  /// tools).
  static constexpr std::size_t kFixedWords = 2 + 12 + 6;  // time, skew; position, rotation;
                                                          // linear, angular velocity

  bool empty() const { return count_ == 0; }
  std::size_t size() const { return count_; }
  std::size_t capacity() const { return capacity_; }
  /// Oldest and newest sequence held (both 0 when empty).
  std::uint64_t first_sequence() const { return count_ ? last_ - count_ + 1 : 0; }
  std::uint64_t last_sequence() const { return last_; }
  bool holds(std::uint64_t sequence) const {
    return count_ && sequence >= first_sequence() && sequence <= last_;
  }

  struct Record {
    std::uint64_t sequence = 0;
    std::int64_t time_ns = 0;
    std::int64_t skew_ns = 0;
    kinematics::Transform T_reference_tool;
    std::optional<machine::PoseVelocity> velocity;
    std::vector<double> values;
    std::vector<double> rates;  ///< mm/s, deg/s; NaN unknown
    std::vector<std::int64_t> sample_times_ns;
    std::vector<machine::DriveSample> drives;
    std::int32_t tool_number = 0;  ///< 0 when the history keeps none
  };
  /// Copies the pose `sequence` (which must be held) into `out`.
  void copy(std::uint64_t sequence, Record& out) const;

  /// Bytes used by the buffer (the bound stated in the docs).
  std::size_t memory_bytes() const;

 private:
  std::size_t capacity_;
  std::size_t axes_;
  std::size_t count_ = 0;
  std::uint64_t last_ = 0;
  std::vector<std::int64_t> times_;  // time, skew per slot
  std::vector<double> geometry_;     // position (3), rotation row-major (9), velocity (6) per slot
  std::vector<double> values_;       // axes per slot
  std::vector<double> rates_;        // axes per slot
  std::vector<std::int64_t> samples_;  // axes per slot
  std::size_t drive_count_;
  std::vector<machine::DriveSample> drives_;  // drive_count per slot
  std::vector<std::int32_t> tools_;           // one per slot with tools, else empty
};

}  // namespace toolpose::service
