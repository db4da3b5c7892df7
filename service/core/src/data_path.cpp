#include "toolpose/service/data_path.hpp"

#include <condition_variable>
#include <functional>
#include <mutex>

#include <spdlog/spdlog.h>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>

#include "toolpose/can/replay_source.hpp"
#include "toolpose/can/socketcan_source.hpp"
#include "toolpose/service/pose_view.hpp"

namespace toolpose::service {

DataPath::DataPath(const machine::MachineSetup& setup, machine::PipelineOptions options,
                   Telemetry& telemetry, double rate)
    : pipeline_(setup, options), telemetry_(telemetry), rate_(rate) {}

void DataPath::on_frames(std::span<const can::CanFrame> frames) {
  // Two clock reads per batch, not per pose: where a system call is dear (a VM, user-mode Linux)
  // they would cost more than the kinematics. Every pose of the batch is charged the latency of
  // the batch's last one, an upper bound.
  receipt_steady_ns_ = steady_now_ns();
  std::uint64_t formed = 0;
  auto on_pose = [this, &formed](const machine::Pose& pose, const machine::LivePoseInfo& info) {
    telemetry_.publish_pose(pose, info);
    ++formed;
  };
  for (const can::CanFrame& f : frames) {
    if (f.error) {
      telemetry_.counters.error_frames.fetch_add(1, std::memory_order_relaxed);
      bus_.on_error_frame(f);
      publish_bus();
    } else {
      bus_.on_frame();
      if (bus_.state() != published_bus_) publish_bus();  // each change said, none skipped
    }
    pipeline_.on_frame(f, on_pose);
  }
  publish_counts();
  if (formed > 0) telemetry_.announce_poses();  // wakes the readers: no one polls
  const std::int64_t published = steady_now_ns();
  for (std::uint64_t i = 0; i < formed; ++i)
    telemetry_.latency.record(published - receipt_steady_ns_);
  if (frames.back().timestamp_ns != can::kNoTimestamp)
    last_frame_source_ns_ = frames.back().timestamp_ns;
  telemetry_.note_frame_time(last_frame_source_ns_, receipt_steady_ns_, rate_);
}

std::optional<std::int64_t> DataPath::cycle_deadline_steady_ns() const {
  const auto deadline = pipeline_.assembler().cycle_deadline_ns();  // source clock
  if (!deadline) return std::nullopt;
  return receipt_steady_ns_ + (*deadline - last_frame_source_ns_);
}

void DataPath::publish_bus() {
  Counters& t = telemetry_.counters;
  for (std::size_t k = 0; k < can::kErrorClasses; ++k)
    t.error_classes[k].store(bus_.counts()[k], std::memory_order_relaxed);
  if (bus_.state() != published_bus_) {
    // Said once per change, as the source's state is.
    if (bus_.state() == can::BusState::error_active || published_bus_ == can::BusState::unknown) {
      spdlog::info("bus {}", can::to_string(bus_.state()));
    } else {
      spdlog::warn("bus {} (was {})", can::to_string(bus_.state()), can::to_string(published_bus_));
    }
    published_bus_ = bus_.state();
    t.bus_state.store(published_bus_, std::memory_order_relaxed);
  }
}

void DataPath::publish_counts() {
  const machine::FrameCounters& c = pipeline_.counters();
  Counters& t = telemetry_.counters;
  t.frames_received.store(c.frames, std::memory_order_relaxed);
  t.frames_decoded.store(c.decoded, std::memory_order_relaxed);
  t.frames_unmapped.store(c.unmapped, std::memory_order_relaxed);
  t.decode_errors.store(c.decode_errors, std::memory_order_relaxed);
  t.poses.store(c.poses, std::memory_order_relaxed);
  t.tool_changes.store(c.tool_changes, std::memory_order_relaxed);
  t.tool_errors.store(c.tool_errors, std::memory_order_relaxed);
  telemetry_.update_axes(pipeline_.assembler().axes());
  if (const machine::DriveMonitor* drives = pipeline_.drives()) telemetry_.update_drives(*drives);
  if (pipeline_.counters().sync_frames > 0)
    telemetry_.update_sync(pipeline_.counters().sync_frames, pipeline_.assembler().sync_counts());
  if (seen_axes_ != 0) note_unheard_axes(false);
}

void DataPath::note_unheard_axes(bool at_end) {
  const machine::PoseAssembler& a = pipeline_.assembler();
  if (a.all_seen()) {
    if (seen_axes_ != 0) telemetry_.set_unheard_axes({});
    seen_axes_ = 0;  // never again: the data path stays free of this once a pose can form
    return;
  }
  if (first_frame_steady_ns_ == 0) first_frame_steady_ns_ = receipt_steady_ns_;
  std::size_t seen = 0;
  for (std::size_t k = 0; k < a.axes().size(); ++k) seen += a.seen(k) ? 1 : 0;
  if (seen != seen_axes_) telemetry_.set_unheard_axes(pipeline_.unheard_axes());
  seen_axes_ = seen;
  // Said in the log once frames have come for 2 s (or the input ended) without a pose.
  constexpr std::int64_t kPatience_ns = 2'000'000'000;
  if (!unheard_logged_ && (at_end || receipt_steady_ns_ - first_frame_steady_ns_ > kPatience_ns)) {
    unheard_logged_ = true;
    spdlog::warn("{}", pipeline_.unheard_axes());
  }
}

void DataPath::on_state(can::SourceState state, std::string_view detail) {
  telemetry_.set_source_state(state, std::string(detail));
  // Said once per change of state (a source retrying with backoff reports the same state again).
  if (logged_state_ && *logged_state_ == state) return;
  logged_state_ = state;
  if (state == can::SourceState::up || state == can::SourceState::finished) {
    spdlog::info("source {}: {}", can::to_string(state), detail);
  } else {
    spdlog::warn("source {}: {}", can::to_string(state), detail);
  }
}

void DataPath::on_dropped(std::uint64_t frames) {
  telemetry_.counters.frames_dropped.fetch_add(frames, std::memory_order_relaxed);
}

void DataPath::on_clock(std::string_view timestamps, std::uint64_t restamped,
                        std::uint64_t held_back) {
  // Frames stamped on a live clock (a socket's, or the wall clock for a replay's untimed
  // frames): the source's time runs at real time, never scaled by a replay rate.
  rate_ = 1;
  if (telemetry_.timestamps() != timestamps) {
    spdlog::info("source stamps frames from the {} clock", timestamps);
    telemetry_.set_timestamps(std::string(timestamps));
  }
  telemetry_.counters.frames_restamped.fetch_add(restamped, std::memory_order_relaxed);
  telemetry_.counters.frames_held_back.fetch_add(held_back, std::memory_order_relaxed);
}

void DataPath::on_clock_step(std::int64_t step_ns, std::int64_t shift_ns) {
  telemetry_.counters.clock_steps.fetch_add(1, std::memory_order_relaxed);
  spdlog::warn(
      "source clock stepped back by {:.3f} s: frame times go on from the last one, {:.3f} s "
      "behind the wall clock in all since the start",
      static_cast<double>(step_ns) / 1e9, static_cast<double>(shift_ns) / 1e9);
}

void DataPath::on_malformed(std::uint64_t line, std::string_view reason) {
  telemetry_.counters.malformed_lines.fetch_add(1, std::memory_order_relaxed);
  spdlog::debug("replay line {}: {}", line, reason);
}

void DataPath::tick(std::int64_t steady_now_ns) {
  bool formed = false;
  pipeline_.advance_to(source_clock_ns(steady_now_ns),
                       [&](const machine::Pose& pose, const machine::LivePoseInfo& info) {
                         telemetry_.publish_pose(pose, info);
                         formed = true;
                       });
  if (!formed) return;
  publish_counts();
  telemetry_.announce_poses();
}

void DataPath::finish() {
  pipeline_.finish([this](const machine::Pose& pose, const machine::LivePoseInfo& info) {
    telemetry_.publish_pose(pose, info);
  });
  publish_counts();
  if (seen_axes_ != 0) note_unheard_axes(true);
  telemetry_.announce_poses();
}

// The steady clock, but a sleep ends early when the runner stops; it beats the source thread's
// heartbeat at least once a second while it sleeps (a replay at a slow rate sleeps long).
struct StoppableClock : can::Clock {
  StoppableClock(std::atomic<bool>& flag, Heartbeat& h) : stop(flag), heartbeat(h) {}
  std::int64_t now_ns() override {
    const std::int64_t now = steady_now_ns();
    heartbeat.beat(now);
    return now;
  }
  void sleep_until(std::int64_t t_ns) override {
    std::unique_lock lock(mutex);
    constexpr std::int64_t kBeat_ns = 1'000'000'000;
    for (std::int64_t now = steady_now_ns(); now < t_ns && !stop.load(); now = steady_now_ns()) {
      heartbeat.beat(now);
      const std::int64_t until = std::min(t_ns, now + kBeat_ns);
      wake.wait_until(lock, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(until)),
                      [this] { return stop.load(); });
    }
    heartbeat.beat(steady_now_ns());
  }
  std::atomic<bool>& stop;
  Heartbeat& heartbeat;
  std::mutex mutex;
  std::condition_variable wake;
};

struct SourceRunner::Impl {
  SourceConfig config;
  DataPath& data;
  std::vector<can::CanFilter> filters;
  std::thread thread;
  std::atomic<bool> stop{false};
  boost::asio::io_context io;  // the SocketCAN source's executor
  Heartbeat heartbeat;
  can::ReadCancel cancel;  // ends a wait on standard input when stopped

  StoppableClock clock{stop, heartbeat};

  // A sink that hands everything on to the next one; those below add to on_frames.
  struct Forwarding : can::FrameSink {
    explicit Forwarding(can::FrameSink& n) : next(n) {}
    void on_frames(std::span<const can::CanFrame> frames) override { next.on_frames(frames); }
    void on_state(can::SourceState state, std::string_view detail) override {
      next.on_state(state, detail);
    }
    void on_dropped(std::uint64_t frames) override { next.on_dropped(frames); }
    void on_clock(std::string_view timestamps, std::uint64_t restamped,
                  std::uint64_t held_back) override {
      next.on_clock(timestamps, restamped, held_back);
    }
    void on_malformed(std::uint64_t line, std::string_view reason) override {
      next.on_malformed(line, reason);
    }
    void on_clock_step(std::int64_t step_ns, std::int64_t shift_ns) override {
      next.on_clock_step(step_ns, shift_ns);
    }
    can::FrameSink& next;
  };

  // Frames reach the data path through here: each batch beats the heartbeat.
  struct Beating : Forwarding {
    Beating(can::FrameSink& s, Heartbeat& h) : Forwarding(s), heartbeat(h) {}
    void on_frames(std::span<const can::CanFrame> frames) override {
      heartbeat.beat(steady_now_ns());
      next.on_frames(frames);
    }
    Heartbeat& heartbeat;
  };

  void run_replay() {
    can::ReplayOptions o;
    o.rate = config.rate;
    o.loop = config.loop;
    o.cancel = &cancel;
    cancel.idle = [this] { heartbeat.beat(steady_now_ns()); };  // a quiet standard input
    Beating sink(data, heartbeat);
    try {
      if (!config.text.empty()) {
        can::ReplaySource(config.name, config.text, o, clock).run(sink, stop);
      } else {
        can::ReplaySource(config.name, o, clock).run(sink, stop);
      }
      data.finish();
    } catch (const std::exception& e) {
      data.on_state(can::SourceState::missing, e.what());
    }
  }

  // Drives that send only on change leave cycles open: a timer closes them at their deadline.
  // It is armed only while a cycle is open, so an idle bus costs nothing.
  struct CycleTimer : Forwarding {
    CycleTimer(DataPath& d, boost::asio::io_context& io) : Forwarding(d), data(d), timer(io) {}
    void on_frames(std::span<const can::CanFrame> frames) override {
      data.on_frames(frames);
      arm();
    }
    void arm() {
      if (armed) return;
      const auto deadline = data.cycle_deadline_steady_ns();
      if (!deadline) return;
      armed = true;
      timer.expires_at(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(*deadline)));
      timer.async_wait([this](const boost::system::error_code& ec) {
        armed = false;
        if (ec) return;
        data.tick(steady_now_ns());
        arm();  // the next open cycle's deadline, if any
      });
    }
    DataPath& data;
    boost::asio::steady_timer timer;
    bool armed = false;
  };

  void run_socketcan() {
    can::SocketCanOptions o;
    o.interface = config.name;
    o.filters = filters;
    o.receive_buffer_bytes = config.receive_buffer_bytes;
    CycleTimer cycles(data, io);
    Beating sink(cycles, heartbeat);
    can::SocketCanSource source(io, o, sink);
    source.start();
    boost::asio::steady_timer beat(io);  // an idle bus: the thread still turns
    std::function<void()> arm_beat = [&] {
      heartbeat.beat(steady_now_ns());
      beat.expires_after(std::chrono::milliseconds(500));
      beat.async_wait([&](const boost::system::error_code& ec) {
        if (!ec) arm_beat();
      });
    };
    arm_beat();
    // An exception out of the source or the data path does not take the process down: the
    // source is reported down (the log says it once) and opened again, as for a missing
    // interface.
    for (;;) {
      try {
        io.run();
        return;  // stopped
      } catch (const std::exception& e) {
        if (stop.load()) return;
        io.restart();
        // A stop between the check above and the restart would be undone by it: look again.
        if (stop.load()) return;
        source.recover(std::string(config.name) + ": the source failed: " + e.what());
      }
    }
  }
};

SourceRunner::SourceRunner(SourceConfig config, DataPath& data, const machine::MachineSetup& setup)
    : impl_(new Impl{std::move(config), data, {}, {}, {}, {}, {}, {}}) {
  for (const auto& id : machine::receive_ids(setup)) impl_->filters.push_back({id.id, id.extended});
}

SourceRunner::~SourceRunner() {
  stop();
}

void SourceRunner::start() {
  impl_->heartbeat.beat(steady_now_ns());
  impl_->thread = std::thread([this] {
    if (impl_->config.kind == SourceConfig::Kind::replay) {
      impl_->run_replay();
    } else {
      impl_->run_socketcan();
    }
    impl_->heartbeat.ended();
  });
}

void SourceRunner::request_stop() {
  {
    std::lock_guard lock(impl_->clock.mutex);
    impl_->stop = true;
  }
  impl_->clock.wake.notify_all();
  impl_->cancel.cancel();
  impl_->io.stop();
}

void SourceRunner::stop() {
  request_stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

bool SourceRunner::alive(std::int64_t steady_now_ns, std::int64_t max_age_ns) const {
  return impl_->heartbeat.alive(steady_now_ns, max_age_ns);
}

}  // namespace toolpose::service
