#pragma once
/// The pose history: a ring buffer of the last N poses, stored compactly (the joint values and
/// sample times, not JSON) and rendered again on request — 100000 poses of a 3-axis machine take
/// 100000 × (24 + 3 × 16) bytes ≈ 7 MB.

#include <cstdint>
#include <span>
#include <vector>

namespace toolpose::service {

class PoseHistory {
 public:
  PoseHistory(std::size_t capacity, std::size_t axis_count);

  /// Appends a pose. Sequences must be consecutive (each one more than the last).
  void push(std::uint64_t sequence, std::int64_t time_ns, std::int64_t skew_ns,
            std::span<const double> values, std::span<const std::int64_t> sample_times_ns);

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
    std::vector<double> values;
    std::vector<std::int64_t> sample_times_ns;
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
  std::vector<std::int64_t> times_;   // time, skew per slot
  std::vector<double> values_;        // axes per slot
  std::vector<std::int64_t> samples_; // axes per slot
};

}  // namespace toolpose::service
