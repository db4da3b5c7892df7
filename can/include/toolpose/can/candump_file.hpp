#pragma once
/// A candump capture as a stream of frames, with every line accounted for (docs/interface.md,
/// "candump lines"): a line is a frame (any style candump prints: the log format and the terminal
/// formats with or without times), a skipped line (blank, a '#' comment, a candump notice such as
/// `DROPCOUNT: ...` or the tab-indented error classes `candump -e` prints under an error frame),
/// or malformed.
///
/// Relative times (`candump -td` or `-tz`, "(000.000125)") look alike line by line: -tz counts
/// from the first frame, -td from the frame before. At the first such line the file is read ahead
/// (what is buffered, up to 4096 lines): if a relative time ever goes down, the times are -td
/// deltas and are summed; otherwise they are -tz offsets and taken as given. Either way a frame's
/// time is then nanoseconds since the capture's first frame.

#include <cstdint>
#include <string>
#include <string_view>

#include "toolpose/can/candump.hpp"
#include "toolpose/can/line_reader.hpp"

namespace toolpose::can {

struct LineCounts {
  std::uint64_t lines = 0;
  std::uint64_t frames = 0;
  std::uint64_t skipped = 0;
  std::uint64_t malformed = 0;
};

class CandumpFile {
 public:
  /// Opens a file ("-" for stdin; .gz read transparently). Throws InputError.
  explicit CandumpFile(const std::string& path, const ReadCancel* cancel = nullptr)
      : reader_(path, 1 << 20, cancel) {}
  /// A recording held in memory.
  CandumpFile(std::string name, std::string_view text) : reader_(std::move(name), text) {}

  enum class Event { frame, malformed, end };

  /// Advances to the next frame or malformed line (skipped lines are only counted). For a
  /// malformed line, error() and line_number() describe it.
  Event next(CanFrame& frame);

  std::string_view error() const { return error_; }
  std::uint64_t line_number() const { return reader_.line_number(); }
  const LineCounts& counts() const { return counts_; }
  const LineReader& reader() const { return reader_; }

  /// How relative times were read (none until the first relative time).
  enum class RelativeTimes { none, offsets, deltas };
  RelativeTimes relative_times() const { return relative_; }

  /// The message for an input that is not empty but holds no frame: `FILE: no candump frame in
  /// N lines` (an empty string when the input is empty or has frames).
  std::string no_frame_error() const;

 private:
  void relative_time(CanFrame& frame);
  RelativeTimes look_ahead(std::int64_t first_ns);

  LineReader reader_;
  LineCounts counts_;
  std::string_view error_;
  bool after_error_frame_ = false;
  RelativeTimes relative_ = RelativeTimes::none;
  std::int64_t delta_sum_ns_ = 0;
};

}  // namespace toolpose::can
