#pragma once
/// A candump log file as a stream of frames, with every line accounted for: a line is a frame, a
/// skipped line (it does not start with '(', as canplayer ignores those), or malformed.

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
  explicit CandumpFile(const std::string& path) : reader_(path) {}
  /// A recording held in memory.
  CandumpFile(std::string name, std::string_view text) : reader_(std::move(name), text) {}

  enum class Event { frame, malformed, end };

  /// Advances to the next frame or malformed line (skipped lines are only counted). For a
  /// malformed line, error() and line_number() describe it.
  Event next(Frame& frame);

  std::string_view error() const { return error_; }
  std::uint64_t line_number() const { return reader_.line_number(); }
  const LineCounts& counts() const { return counts_; }
  const LineReader& reader() const { return reader_; }

 private:
  LineReader reader_;
  LineCounts counts_;
  std::string_view error_;
};

}  // namespace toolpose::can
