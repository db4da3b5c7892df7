#pragma once
/// The data path: frames from a source through the pose pipeline into the telemetry. Runs on its
/// own thread, never waits on a client, and allocates nothing per frame.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "toolpose/can/source.hpp"
#include "toolpose/machine/pose_pipeline.hpp"
#include "toolpose/service/systemd.hpp"
#include "toolpose/service/telemetry.hpp"

namespace toolpose::service {

class DataPath : public can::FrameSink {
 public:
  /// `rate`: how fast source time runs against the steady clock (1 live, the replay rate).
  DataPath(const machine::MachineSetup& setup, machine::PipelineOptions options,
           Telemetry& telemetry, double rate);

  void on_frames(std::span<const can::CanFrame> frames) override;
  void on_state(can::SourceState state, std::string_view detail) override;
  void on_dropped(std::uint64_t frames) override;
  void on_clock(std::string_view timestamps, std::uint64_t restamped,
                std::uint64_t held_back) override;
  void on_malformed(std::uint64_t line, std::string_view reason) override;
  void on_clock_step(std::int64_t step_ns, std::int64_t shift_ns) override;

  /// Time passes without frames (live sources): closes a timed-out cycle. The time is judged on
  /// the source's clock — the frames' own timestamps (kernel or hardware), extrapolated from the
  /// newest frame by the steady clock — never the wall clock against hardware stamps.
  void tick(std::int64_t steady_now_ns);
  /// When (steady clock ns) the open cycle times out, for a timer; nullopt when none is open.
  std::optional<std::int64_t> cycle_deadline_steady_ns() const;
  /// The source's clock at a steady-clock time: the newest frame's time plus the steady time
  /// since it arrived.
  std::int64_t source_clock_ns(std::int64_t steady_now_ns) const {
    return last_frame_source_ns_ + (steady_now_ns - receipt_steady_ns_);
  }
  /// The end of a replay: forms the open cycle.
  void finish();

 private:
  void publish_counts();
  void publish_bus();
  can::BusState published_bus_ = can::BusState::unknown;

  machine::PosePipeline pipeline_;
  can::BusStateTracker bus_;
  Telemetry& telemetry_;
  double rate_;
  std::optional<can::SourceState> logged_state_;  // the state the log last said
  // Until every axis is heard: how many were when the health detail was last set, when the first
  // frame came (steady clock), and whether the log has named the silent axes.
  std::size_t seen_axes_ = SIZE_MAX;
  std::int64_t first_frame_steady_ns_ = 0;
  bool unheard_logged_ = false;
  void note_unheard_axes(bool at_end);
  std::int64_t receipt_steady_ns_ = 0;     // steady clock: when the newest batch arrived
  std::int64_t last_frame_source_ns_ = 0;  // source clock: the newest timed frame's stamp
};

/// What to read frames from.
struct SourceConfig {
  enum class Kind { socketcan, replay } kind = Kind::replay;
  std::string name;       ///< interface, file, or "demo"
  std::string_view text;  ///< an in-memory recording (the demo), else empty
  double rate = 1;        ///< replay speed factor; 0 = as fast as possible
  bool loop = false;
  int receive_buffer_bytes = 0;  ///< SocketCAN: SO_RCVBUF, 0 = system default
};

/// Runs a source on its own thread, feeding a DataPath.
class SourceRunner {
 public:
  /// A SocketCAN source receives only the frames the machine reads (machine::receive_ids).
  SourceRunner(SourceConfig config, DataPath& data, const machine::MachineSetup& setup);
  ~SourceRunner();
  void start();
  /// Stops the source and waits for its thread.
  void stop();
  /// Tells the source to stop, without waiting (from a signal handler on the I/O thread: a
  /// source that waits on a pipe ends its wait, then its thread ends).
  void request_stop();
  /// The source thread turned within `max_age_ns` of now, or has ended (the systemd watchdog).
  bool alive(std::int64_t steady_now_ns, std::int64_t max_age_ns) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace toolpose::service
