#include "toolpose/service/telemetry.hpp"

#include <algorithm>
#include <limits>

namespace toolpose::service {

void LatencyHistogram::record(std::int64_t ns) {
  const double s = static_cast<double>(ns) / 1e9;
  std::size_t b = 0;
  while (b < kBounds.size() && s > kBounds[b]) ++b;
  buckets_[b].fetch_add(1, std::memory_order_relaxed);
  sum_ns_.fetch_add(ns, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  std::int64_t prev = max_ns_.load(std::memory_order_relaxed);
  while (ns > prev && !max_ns_.compare_exchange_weak(prev, ns)) {
  }
}

std::array<std::uint64_t, LatencyHistogram::kBounds.size() + 1> LatencyHistogram::cumulative()
    const {
  std::array<std::uint64_t, kBounds.size() + 1> c{};
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    total += buckets_[i].load(std::memory_order_relaxed);
    c[i] = total;
  }
  return c;
}

double LatencyHistogram::quantile_bound(double q) const {
  const auto c = cumulative();
  const double target = q * static_cast<double>(c.back());
  for (std::size_t i = 0; i < kBounds.size(); ++i) {
    if (static_cast<double>(c[i]) >= target && c.back() > 0) return kBounds[i];
  }
  return std::numeric_limits<double>::infinity();
}

Telemetry::Telemetry(std::size_t history_capacity, std::size_t axis_count, std::size_t drive_count,
                     bool tools)
    : history_(history_capacity, axis_count, drive_count, tools),
      axes_(axis_count),
      times_scratch_(axis_count) {
  drives_.nodes.resize(drive_count);
  drives_.emcy_counts.resize(drive_count);
}

void Telemetry::publish_pose(const machine::Pose& pose, const machine::LivePoseInfo& info) {
  std::lock_guard lock(mu_);
  for (std::size_t i = 0; i < info.samples.size(); ++i) times_scratch_[i] = info.samples[i].time_ns;
  history_.push(info.sequence, info.time_ns, info.skew_ns, pose.T_reference_tool, pose.velocity,
                pose.values, info.rates, times_scratch_, info.drives, info.tool_number);
}

void Telemetry::update_drives(const machine::DriveMonitor& drives) {
  std::lock_guard lock(mu_);
  std::copy(drives.nodes().begin(), drives.nodes().end(), drives_.nodes.begin());
  std::copy(drives.emcy_counts().begin(), drives.emcy_counts().end(), drives_.emcy_counts.begin());
  drives_.counters = drives.counters();
}

void Telemetry::update_sync(std::uint64_t sync_frames,
                            const machine::PoseAssembler::SyncCounts& counts) {
  std::lock_guard lock(mu_);
  sync_ = {sync_frames, counts.periods, counts.incomplete};
}

DriveTelemetry Telemetry::drives() const {
  std::lock_guard lock(mu_);
  return drives_;
}

SyncTelemetry Telemetry::sync() const {
  std::lock_guard lock(mu_);
  return sync_;
}

void Telemetry::update_axes(std::span<const machine::AxisState> axes) {
  std::lock_guard lock(mu_);
  for (std::size_t i = 0; i < axes.size(); ++i)
    axes_[i] = {axes[i].value, axes[i].time_ns, axes[i].updates};
}

void Telemetry::note_frame_time(std::int64_t frame_ns, std::int64_t steady_ns, double rate) {
  std::lock_guard lock(mu_);
  last_frame_ns_ = frame_ns;
  last_frame_steady_ns_ = steady_ns;
  rate_ = rate;
  any_frame_ = true;
}

void Telemetry::set_source_state(can::SourceState state, std::string detail) {
  std::lock_guard lock(mu_);
  state_ = state;
  state_detail_ = std::move(detail);
}

Telemetry::Snapshot Telemetry::history_bounds() const {
  std::lock_guard lock(mu_);
  return {history_.first_sequence(), history_.last_sequence(), history_.empty()};
}

bool Telemetry::copy_pose(std::uint64_t sequence, PoseHistory::Record& out) const {
  std::lock_guard lock(mu_);
  if (!history_.holds(sequence)) return false;
  history_.copy(sequence, out);
  return true;
}

std::vector<AxisSnapshot> Telemetry::axes() const {
  std::lock_guard lock(mu_);
  return axes_;
}

void Telemetry::set_timestamps(std::string clock) {
  std::lock_guard lock(mu_);
  timestamps_ = std::move(clock);
}

std::string Telemetry::timestamps() const {
  std::lock_guard lock(mu_);
  return timestamps_;
}

void Telemetry::set_unheard_axes(std::string unheard) {
  std::lock_guard lock(mu_);
  unheard_axes_ = std::move(unheard);
}

std::pair<can::SourceState, std::string> Telemetry::source_state() const {
  std::lock_guard lock(mu_);
  if (unheard_axes_.empty()) return {state_, state_detail_};
  return {state_, state_detail_ + "; " + unheard_axes_};
}

std::int64_t Telemetry::source_now_ns(std::int64_t steady_now_ns) const {
  std::lock_guard lock(mu_);
  const double elapsed = static_cast<double>(steady_now_ns - last_frame_steady_ns_) * rate_;
  return last_frame_ns_ + static_cast<std::int64_t>(elapsed);
}

bool Telemetry::any_frame() const {
  std::lock_guard lock(mu_);
  return any_frame_;
}

std::size_t Telemetry::history_memory_bytes() const {
  std::lock_guard lock(mu_);
  return history_.memory_bytes();
}

std::size_t Telemetry::history_capacity() const {
  std::lock_guard lock(mu_);
  return history_.capacity();
}

}  // namespace toolpose::service
