#pragma once
/// Replays a candump log as a frame source: as fast as possible, at real time, or at a rate
/// factor; optionally looping; long gaps shortened like canplayer's -s. Pacing uses an injected
/// Clock, so tests run instantly.

#include <atomic>
#include <cstdint>
#include <string>

#include "toolpose/can/line_reader.hpp"
#include "toolpose/can/source.hpp"

namespace toolpose::can {

struct ReplayOptions {
  double rate = 1;  ///< speed factor: 1 = real time, 2 = twice as fast, 0 = as fast as possible
  bool loop = false;
  /// Recorded gaps longer than this are played as this long (canplayer -s); 0 keeps all gaps.
  std::int64_t max_gap_ns = 1'000'000'000;
  std::size_t batch = 64;  ///< frames per on_frames call when not paced (rate 0)
  /// Ends a wait for a pipe's next line (standard input) when the source is stopped.
  const ReadCancel* cancel = nullptr;
};

class ReplaySource {
 public:
  ReplaySource(std::string path, ReplayOptions options, Clock& clock);
  /// Replays a recording held in memory (which must outlive the source); `name` labels it.
  ReplaySource(std::string name, std::string_view text, ReplayOptions options, Clock& clock);

  /// Plays the file into `sink` until its end (or forever with loop) or until `stop` is set.
  /// Looped passes shift the timestamps by the recording's length, so time keeps increasing.
  /// Throws InputError when the file cannot be read.
  void run(FrameSink& sink, const std::atomic<bool>& stop);

  /// Frames delivered so far.
  std::uint64_t frames() const { return frames_; }
  std::uint64_t passes() const { return passes_; }

 private:
  std::string path_;
  std::string_view text_;
  bool in_memory_ = false;
  ReplayOptions options_;
  Clock& clock_;
  std::uint64_t frames_ = 0;
  std::uint64_t passes_ = 0;
};

}  // namespace toolpose::can
