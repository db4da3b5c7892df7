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

void ReplaySource::run(FrameSink& sink, const std::atomic<bool>& stop) {
  sink.on_state(SourceState::up, path_);
  std::vector<CanFrame> batch;
  batch.reserve(options_.batch);
  const bool paced = options_.rate > 0;
  std::int64_t shift_ns = 0;  // added to recorded times in later passes
  std::int64_t play_ns = 0;   // recording time played so far, gaps shortened
  std::int64_t previous_ns = 0;
  bool have_previous = false;
  const std::int64_t start_wall = clock_.now_ns();
  // The wall time the source last woke for (frames due by then go in its batch), and the
  // batching window: 1 ms of recorded time.
  std::int64_t wake_ns = start_wall;
  const std::int64_t window_ns = paced ? static_cast<std::int64_t>(1'000'000.0 / options_.rate) : 0;
  bool said_wall_clock = false;
  auto flush = [&] {
    if (!batch.empty()) sink.on_frames(batch);
    batch.clear();
  };

  // Looping (docs/interface.md, "Replay"): the first burst of the recording (its frames up to
  // the first id's second report, which gives the period) and the last burst of each pass. The
  // next pass goes on one period after the last burst; a recording whose last burst repeats its
  // first (a closed program, which ends where it starts) plays on from its second burst, so
  // the wrap forms no pose of its own.
  struct Key {
    std::uint32_t id;
    bool extended;
    std::uint8_t length;
    decltype(CanFrame::data) data;
    bool operator==(const Key&) const = default;
  };
  auto key_of = [](const CanFrame& f) { return Key{f.id, f.extended, f.length, f.data}; };
  constexpr std::size_t kMaxBurst = 64;  // a first id that does not repeat soon gives no period
  std::vector<Key> first_burst;
  bool first_burst_done = false;
  std::int64_t period_ns = 0;
  std::size_t skip_first = 0;  // frames at the start of later passes not played again
  struct Seen {
    Key key;
    std::int64_t ns;
  };
  std::vector<Seen> tail;  // the pass's last first_burst.size() frames, oldest first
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
        flush();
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
      if (options_.loop && passes_ == 0 && !first_burst_done && first_burst.size() <= kMaxBurst) {
        if (!first_burst.empty() && f.id == first_burst.front().id &&
            f.extended == first_burst.front().extended) {
          first_burst_done = true;
          period_ns = f.timestamp_ns - first_ns;
        } else {
          first_burst.push_back(key_of(f));
        }
      }
      if (options_.loop && tail.size() <= kMaxBurst) {
        tail.push_back({key_of(f), f.timestamp_ns});
        if (first_burst_done && tail.size() > first_burst.size()) tail.erase(tail.begin());
      }
      if (index++ < skip_first) {
        if (!any) first_ns = f.timestamp_ns;
        any = true;
        last_ns = f.timestamp_ns;
        continue;  // the closed program's first burst: played as the last one of the pass before
      }
      if (!any) first_ns = f.timestamp_ns;
      if (any && first_gap_ns == 0) first_gap_ns = f.timestamp_ns - first_ns;
      any = true;
      last_ns = f.timestamp_ns;
      f.timestamp_ns += shift_ns;
      if (have_previous) {
        std::int64_t gap = f.timestamp_ns - previous_ns;
        if (gap < 0) gap = 0;
        if (options_.max_gap_ns > 0 && gap > options_.max_gap_ns) gap = options_.max_gap_ns;
        play_ns += gap;
      }
      have_previous = true;
      previous_ns = f.timestamp_ns;
      if (paced) {
        // A quiet replay (docs/interface.md, "Replay"): a frame that is not due yet ends the
        // batch, and the source sleeps until it is due plus 1 ms of recorded time, then hands
        // over every frame due by then in one batch: at most one wake-up per millisecond of the
        // recording, whatever its frame rate. Frames are never early, and at most 1 ms late;
        // their times are the recording's.
        const auto due =
            start_wall + static_cast<std::int64_t>(static_cast<double>(play_ns) / options_.rate);
        if (due > wake_ns) {
          flush();
          wake_ns = due + window_ns;
          clock_.sleep_until(wake_ns);
        }
      }
      if (untimed) {
        f.timestamp_ns = realtime_now_ns();
        // Stamped from the wall clock, which runs at real time whatever the replay's rate:
        // the sink must not scale it (docs/interface.md, "One clock per source").
        if (!said_wall_clock) sink.on_clock("software", 0, 0);
        said_wall_clock = true;
      }
      batch.push_back(f);
      ++frames_;
      if (batch.size() >= options_.batch) flush();
    }
    flush();
    ++passes_;
    if (!any) break;  // an empty file does not loop forever
    if (first_burst_done && passes_ == 1) {
      bool closed = tail.size() == first_burst.size();  // the last burst equals the first one
      for (std::size_t k = 0; closed && k < first_burst.size(); ++k)
        closed = tail[k].key == first_burst[k];
      skip_first = closed ? first_burst.size() : 0;
    }
    if (first_burst_done && tail.size() == first_burst.size()) {
      // The next pass's first burst (or, closed, its second) one period after the last burst.
      const std::int64_t last_burst_ns = tail.front().ns;
      shift_ns += (last_burst_ns - first_ns) + (skip_first > 0 ? 0 : period_ns);
    } else {
      // No period (no id reported twice): the next pass one first-gap after the last frame.
      shift_ns += (last_ns - first_ns) + (first_gap_ns > 0 ? first_gap_ns : 1'000'000);
    }
  } while (options_.loop && !stop.load());
  sink.on_state(SourceState::finished, path_);
}

}  // namespace toolpose::can
