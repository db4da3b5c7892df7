#pragma once
/// Reading candump logs for the tools: malformed lines reported as `FILE:LINE: reason` on stderr
/// (the first 20, then a count), or ending the run under --strict; more than a few lines not
/// read as frames said on stderr at the end; an input without any frame refused
/// (docs/interface.md, "candump lines").

#include <cstdint>
#include <ostream>
#include <string>

#include "toolpose/can/candump_file.hpp"

namespace toolpose::tools {

/// A malformed line under --strict, or an input without any frame: exit code 1, the message
/// printed as it is (it starts with the file name).
class StrictError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class MalformedReport {
 public:
  MalformedReport(std::ostream& err, std::string file, bool strict)
      : err_(err), file_(std::move(file)), strict_(strict) {}

  /// Reports one malformed line; throws StrictError under --strict.
  void report(std::uint64_t line, std::string_view reason);
  /// Writes the count of lines not shown, and how many lines were skipped or malformed when
  /// there are more than kFew of them; `FILE: empty` for an input without a single line.
  void finish(const can::LineCounts& counts);

  static constexpr std::uint64_t kShown = 20;
  static constexpr std::uint64_t kFew = 3;

 private:
  std::ostream& err_;
  std::string file_;
  bool strict_;
  std::uint64_t count_ = 0;
};

/// Reads every frame of `file`, reporting malformed lines; `on_frame(const can::CanFrame&)` per
/// frame and `on_progress(bytes done, bytes total)` every 2^20 lines.
template <class OnFrame, class OnProgress>
void read_frames(can::CandumpFile& file, MalformedReport& report, OnFrame&& on_frame,
                 OnProgress&& on_progress) {
  can::CanFrame frame;
  std::uint64_t next_progress = 1 << 20;
  for (;;) {
    const auto event = file.next(frame);
    if (event == can::CandumpFile::Event::end) break;
    if (event == can::CandumpFile::Event::malformed) {
      report.report(file.line_number(), file.error());
    } else {
      on_frame(static_cast<const can::CanFrame&>(frame));
    }
    if (file.counts().lines >= next_progress) {
      next_progress += 1 << 20;
      on_progress(file.reader().position(), file.reader().size());
    }
  }
  report.finish(file.counts());
  const std::string empty = file.no_frame_error();
  if (!empty.empty()) throw StrictError(empty);
}

}  // namespace toolpose::tools
