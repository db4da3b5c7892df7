#include "toolpose/can/replay_source.hpp"

#include <array>
#include <optional>
#include <vector>

#include "toolpose/can/candump_file.hpp"

namespace toolpose::can {

ReplaySource::ReplaySource(std::string path, ReplayOptions options, Clock& clock)
    : path_(std::move(path)), options_(options), clock_(clock) {}

ReplaySource::ReplaySource(std::string name, std::string_view text, ReplayOptions options,
                           Clock& clock)
    : path_(std::move(name)), text_(text), in_memory_(true), options_(options), clock_(clock) {}

namespace {

// Looping (docs/interface.md, "Replay"): the first burst of the recording (its frames up to
// the first id's second report, which gives the period) and the last burst of each pass. The
// next pass goes on one period after the last burst; a recording whose last burst repeats its
// first (a closed program, which ends where it starts) plays on from its second burst, so
// the wrap forms no pose of its own.
class LoopSeam {
 public:
  // A frame of a pass, as recorded; `first_ns` is the pass's first frame's time.
  void observe(const CanFrame& f, std::int64_t first_ns, bool first_pass) {
    if (first_pass && !first_burst_done_ && first_burst_.size() <= kMaxBurst) {
      if (!first_burst_.empty() && f.id == first_burst_.front().id &&
          f.extended == first_burst_.front().extended) {
        first_burst_done_ = true;
        period_ns_ = f.timestamp_ns - first_ns;
      } else {
        first_burst_.push_back(key_of(f));
      }
    }
    if (tail_.size() <= kMaxBurst) {
      tail_.push_back({key_of(f), f.timestamp_ns});
      if (first_burst_done_ && tail_.size() > first_burst_.size()) tail_.erase(tail_.begin());
    }
  }
  // After pass number `passes` (first_ns..last_ns as recorded, first_gap_ns its first
  // interval): how much later than this pass the next one plays.
  std::int64_t shift_after(std::uint64_t passes, std::int64_t first_ns, std::int64_t last_ns,
                           std::int64_t first_gap_ns) {
    if (first_burst_done_ && passes == 1) {
      bool closed = tail_.size() == first_burst_.size();  // the last burst equals the first one
      for (std::size_t k = 0; closed && k < first_burst_.size(); ++k)
        closed = tail_[k].key == first_burst_[k];
      skip_first_ = closed ? first_burst_.size() : 0;
    }
    if (first_burst_done_ && tail_.size() == first_burst_.size()) {
      // The next pass's first burst (or, closed, its second) one period after the last burst.
      const std::int64_t last_burst_ns = tail_.front().ns;
      return (last_burst_ns - first_ns) + (skip_first_ > 0 ? 0 : period_ns_);
    }
    // No period (no id reported twice): the next pass one first-gap after the last frame.
    return (last_ns - first_ns) + (first_gap_ns > 0 ? first_gap_ns : 1'000'000);
  }
  // Frames at the start of later passes not played again.
  std::size_t skip_first() const { return skip_first_; }

 private:
  struct Key {
    std::uint32_t id;
    bool extended;
    std::uint8_t length;
    decltype(CanFrame::data) data;
    bool operator==(const Key&) const = default;
  };
  static Key key_of(const CanFrame& f) { return Key{f.id, f.extended, f.length, f.data}; }
  static constexpr std::size_t kMaxBurst = 64;  // a first id that does not repeat soon: no period
  struct Seen {
    Key key;
    std::int64_t ns;
  };
  std::vector<Key> first_burst_;
  bool first_burst_done_ = false;
  std::int64_t period_ns_ = 0;
  std::size_t skip_first_ = 0;
  std::vector<Seen> tail_;  // the pass's last first_burst_.size() frames, oldest first
};

// Hands the frames over in batches, paced at the replay's rate.
class Pacer {
 public:
  Pacer(const ReplayOptions& options, Clock& clock, FrameSink& sink)
      : options_(options),
        clock_(clock),
        sink_(sink),
        paced_(options.rate > 0),
        start_wall_(clock.now_ns()),
        wake_ns_(start_wall_),
        window_ns_(paced_ ? static_cast<std::int64_t>(1'000'000.0 / options.rate) : 0) {
    batch_.reserve(options.batch);
  }
  // `f` with its time in the replay's (the loop's shift added); `untimed` when the recording
  // had none.
  void play(CanFrame f, bool untimed) {
    if (have_previous_) {
      std::int64_t gap = f.timestamp_ns - previous_ns_;
      if (gap < 0) gap = 0;
      if (options_.max_gap_ns > 0 && gap > options_.max_gap_ns) gap = options_.max_gap_ns;
      play_ns_ += gap;
    }
    have_previous_ = true;
    previous_ns_ = f.timestamp_ns;
    if (paced_) {
      // A quiet replay (docs/interface.md, "Replay"): a frame that is not due yet ends the
      // batch, and the source sleeps until it is due plus 1 ms of recorded time, then hands
      // over every frame due by then in one batch: at most one wake-up per millisecond of the
      // recording, whatever its frame rate. Frames are never early, and at most 1 ms late;
      // their times are the recording's.
      const auto due =
          start_wall_ + static_cast<std::int64_t>(static_cast<double>(play_ns_) / options_.rate);
      if (due > wake_ns_) {
        flush();
        wake_ns_ = due + window_ns_;
        clock_.sleep_until(wake_ns_);
      }
    }
    if (untimed) {
      f.timestamp_ns = realtime_now_ns();
      // Stamped from the wall clock, which runs at real time whatever the replay's rate:
      // the sink must not scale it (docs/interface.md, "One clock per source").
      if (!said_wall_clock_) sink_.on_clock("software", 0, 0);
      said_wall_clock_ = true;
    }
    batch_.push_back(f);
    if (batch_.size() >= options_.batch) flush();
  }
  void flush() {
    if (!batch_.empty()) sink_.on_frames(batch_);
    batch_.clear();
  }

 private:
  const ReplayOptions& options_;
  Clock& clock_;
  FrameSink& sink_;
  std::vector<CanFrame> batch_;
  const bool paced_;
  std::int64_t play_ns_ = 0;  // recording time played so far, gaps shortened
  std::int64_t previous_ns_ = 0;
  bool have_previous_ = false;
  const std::int64_t start_wall_;
  // The wall time the source last woke for (frames due by then go in its batch), and the
  // batching window: 1 ms of recorded time.
  std::int64_t wake_ns_;
  const std::int64_t window_ns_;
  bool said_wall_clock_ = false;
};

}  // namespace

void ReplaySource::run(FrameSink& sink, const std::atomic<bool>& stop) {
  sink.on_state(SourceState::up, path_);
  Pacer pacer(options_, clock_, sink);
  LoopSeam seam;
  std::int64_t shift_ns = 0;  // added to recorded times in later passes
  do {
    std::optional<CandumpFile> opened;
    if (in_memory_) {
      opened.emplace(path_, text_);
    } else {
      opened.emplace(path_, options_.cancel);
    }
    CandumpFile& file = *opened;
    CanFrame f;
    std::int64_t first_ns = 0, last_ns = 0, first_gap_ns = 0;
    bool any = false;
    std::size_t index = 0;  // of the frame in this pass
    for (;;) {
      if (stop.load(std::memory_order_relaxed)) {
        pacer.flush();
        return;
      }
      const auto event = file.next(f);
      if (event == CandumpFile::Event::end) break;
      if (event == CandumpFile::Event::malformed) {
        sink.on_malformed(file.line_number(), file.error());
        continue;
      }
      // A frame without time (a `candump vcan0` capture) plays 1 ms after the one before, and
      // is stamped with the wall clock when it is handed over, as a live bus would be.
      const bool untimed = f.timestamp_ns == kNoTimestamp;
      if (untimed) f.timestamp_ns = (any ? last_ns : 0) + 1'000'000;
      if (options_.loop) seam.observe(f, first_ns, passes_ == 0);
      if (!any) first_ns = f.timestamp_ns;
      const bool skipped = index++ < seam.skip_first();
      // The closed program's first burst is played as the last one of the pass before.
      if (!skipped && any && first_gap_ns == 0) first_gap_ns = f.timestamp_ns - first_ns;
      any = true;
      last_ns = f.timestamp_ns;
      if (skipped) continue;
      f.timestamp_ns += shift_ns;
      pacer.play(f, untimed);
      ++frames_;
    }
    pacer.flush();
    ++passes_;
    if (!any) break;  // an empty file does not loop forever
    shift_ns += seam.shift_after(passes_, first_ns, last_ns, first_gap_ns);
  } while (options_.loop && !stop.load());
  sink.on_state(SourceState::finished, path_);
}

}  // namespace toolpose::can
