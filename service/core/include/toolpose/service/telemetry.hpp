#pragma once
/// What the data path publishes and the HTTP side reads: the pose history, the axes, the source
/// state and the counters. The data path holds the lock only to copy a few numbers in.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "toolpose/can/bus_state.hpp"
#include "toolpose/can/source.hpp"
#include "toolpose/machine/pose_assembler.hpp"
#include "toolpose/machine/pose_json.hpp"
#include "toolpose/service/history.hpp"

namespace toolpose::service {

/// Frame receipt → pose published, in seconds; Prometheus buckets.
class LatencyHistogram {
 public:
  /// Bucket bounds in seconds: fine below 10 µs, where an unloaded service's poses land.
  static constexpr std::array<double, 14> kBounds = {
      1e-6, 2.5e-6, 5e-6, 1e-5, 2.5e-5, 5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2, 1e-1};
  void record(std::int64_t ns);
  /// Cumulative counts per bound, then +Inf; the sum in seconds; the count.
  std::array<std::uint64_t, kBounds.size() + 1> cumulative() const;
  double sum_seconds() const { return static_cast<double>(sum_ns_.load()) / 1e9; }
  std::uint64_t count() const { return count_.load(); }
  /// The smallest bucket bound (seconds) at or above quantile q, for reports; +inf if beyond.
  double quantile_bound(double q) const;
  std::int64_t max_ns() const { return max_ns_.load(); }

 private:
  std::array<std::atomic<std::uint64_t>, kBounds.size() + 1> buckets_{};
  std::atomic<std::int64_t> sum_ns_{0};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::int64_t> max_ns_{0};
};

struct Counters {
  std::atomic<std::uint64_t> frames_received{0};
  std::atomic<std::uint64_t> frames_decoded{0};
  std::atomic<std::uint64_t> frames_unmapped{0};
  std::atomic<std::uint64_t> frames_dropped{0};
  std::atomic<std::uint64_t> frames_restamped{0};  ///< lacked the source clock's stamp
  std::atomic<std::uint64_t> frames_held_back{0};  ///< stamped before the previous frame
  std::atomic<std::uint64_t> clock_steps{0};       ///< the source's clock stepped back
  std::atomic<std::uint64_t> decode_errors{0};
  std::atomic<std::uint64_t> error_frames{0};
  /// The bus state from the error frames (docs/interface.md, "Bus state"), and each class.
  std::atomic<can::BusState> bus_state{can::BusState::unknown};
  std::array<std::atomic<std::uint64_t>, can::kErrorClasses> error_classes{};
  std::atomic<std::uint64_t> malformed_lines{0};
  std::atomic<std::uint64_t> poses{0};
  std::atomic<std::uint64_t> tool_changes{0};  ///< machines with tools: tool numbers that changed
  std::atomic<std::uint64_t> tool_errors{0};   ///< tool-number samples that are no tool number
  std::atomic<std::uint64_t> internal_errors{0};  ///< exceptions out of I/O-thread handlers
  std::atomic<std::uint64_t> reloads_ok{0};       ///< SIGHUP: files (tokens, TLS) reloaded
  std::atomic<std::uint64_t> reloads_failed{0};   ///< SIGHUP: files that did not load (kept)
  std::atomic<std::uint64_t> sighups{0};          ///< SIGHUPs handled (whatever they reloaded)
};

struct AxisSnapshot {
  double value = 0;
  std::int64_t time_ns = 0;
  std::uint64_t updates = 0;
};

/// A CANopen bus as the data path last saw it (docs/interface.md, "What the interfaces show").
struct DriveTelemetry {
  std::vector<machine::DriveSample> nodes;  ///< per node, DriveLayout::node_ids order
  std::vector<std::uint64_t> emcy_counts;   ///< per node
  machine::DriveCounters counters;
};

/// SYNC periods (machines with a SYNC COB-ID).
struct SyncTelemetry {
  std::uint64_t syncs = 0;  ///< SYNC frames received
  std::uint64_t periods = 0;
  std::uint64_t incomplete = 0;
};

class Telemetry {
 public:
  /// `drive_count`: the CANopen nodes (0 for other machines).
  Telemetry(std::size_t history_capacity, std::size_t axis_count, std::size_t drive_count = 0,
            bool tools = false);

  // --- data path ---
  void publish_pose(const machine::Pose& pose, const machine::LivePoseInfo& info);
  void update_axes(std::span<const machine::AxisState> axes);
  void update_drives(const machine::DriveMonitor& drives);
  void update_sync(std::uint64_t sync_frames, const machine::PoseAssembler::SyncCounts& counts);
  /// The source's clock: the newest frame time and when (steady ns) it arrived, and how fast
  /// source time runs against the steady clock (1 live; the replay rate; 0 frozen).
  void note_frame_time(std::int64_t frame_ns, std::int64_t steady_ns, double rate);
  void set_source_state(can::SourceState state, std::string detail);
  /// Why no pose has been formed (machine::PosePipeline::unheard_axes), "" once one has:
  /// /healthz adds it to the source's detail.
  void set_unheard_axes(std::string unheard);
  /// The clock a live source stamps from ("hardware" or "software"; "" for a replay).
  void set_timestamps(std::string clock);
  std::string timestamps() const;
  /// New poses are in the history: calls each listener, coalesced — once until that listener's
  /// side calls poses_taken(). A listener must only hand the news over (post it), not block.
  void announce_poses() {
    for (const auto& l : listeners_) {
      if (!l->announced.exchange(true, std::memory_order_acq_rel)) l->notify();
    }
  }

  // --- readers ---
  /// Adds one who is told of new poses (the HTTP server posts "new poses" to its io_context; the
  /// MQTT publisher wakes its thread); returns its id. Added before the data path starts.
  std::size_t add_pose_listener(std::function<void()> notify) {
    listeners_.push_back(std::make_unique<Listener>());
    listeners_.back()->notify = std::move(notify);
    return listeners_.size() - 1;
  }
  /// Listener `id` has taken the news: the next new pose announces to it again.
  void poses_taken(std::size_t id) {
    listeners_[id]->announced.store(false, std::memory_order_release);
  }

  struct Snapshot {
    std::uint64_t first_sequence = 0;
    std::uint64_t last_sequence = 0;
    bool empty = true;
  };
  Snapshot history_bounds() const;
  /// Copies pose `sequence`; false when the history no longer (or not yet) holds it.
  bool copy_pose(std::uint64_t sequence, PoseHistory::Record& out) const;
  /// The latest value of every axis (updates == 0: never seen).
  std::vector<AxisSnapshot> axes() const;
  DriveTelemetry drives() const;
  SyncTelemetry sync() const;
  std::pair<can::SourceState, std::string> source_state() const;
  /// The source's time now (ns since the epoch), extrapolated from the newest frame.
  std::int64_t source_now_ns(std::int64_t steady_now_ns) const;
  bool any_frame() const;
  std::size_t history_memory_bytes() const;
  std::size_t history_capacity() const;

  Counters counters;
  LatencyHistogram latency;

 private:
  struct Listener {
    std::function<void()> notify;
    std::atomic<bool> announced{false};
  };
  std::vector<std::unique_ptr<Listener>> listeners_;
  mutable std::mutex mu_;
  PoseHistory history_;
  std::vector<AxisSnapshot> axes_;
  DriveTelemetry drives_;
  SyncTelemetry sync_;
  std::vector<std::int64_t> times_scratch_;
  can::SourceState state_ = can::SourceState::missing;
  std::string state_detail_ = "starting";
  std::string unheard_axes_;
  std::string timestamps_;
  std::int64_t last_frame_ns_ = 0;
  std::int64_t last_frame_steady_ns_ = 0;
  double rate_ = 1;
  bool any_frame_ = false;
};

}  // namespace toolpose::service
