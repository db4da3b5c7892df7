#include "toolpose/can/candump_file.hpp"

namespace toolpose::can {

CandumpFile::Event CandumpFile::next(CanFrame& frame) {
  std::string_view line;
  while (reader_.next(line)) {
    ++counts_.lines;
    // candump -e prints an error frame's classes on the lines after it, each after a tab.
    if (after_error_frame_ && !line.empty() && line.front() == '\t') {
      ++counts_.skipped;
      continue;
    }
    after_error_frame_ = false;
    const LineResult r = parse_candump_line(line, frame);
    switch (r.kind) {
      case LineKind::skipped:
        ++counts_.skipped;
        continue;
      case LineKind::malformed:
        ++counts_.malformed;
        error_ = r.error;
        return Event::malformed;
      case LineKind::frame:
        ++counts_.frames;
        after_error_frame_ = frame.error;
        if (r.relative_time) relative_time(frame);
        return Event::frame;
    }
  }
  return Event::end;
}

void CandumpFile::relative_time(CanFrame& frame) {
  if (relative_ == RelativeTimes::none) relative_ = look_ahead(frame.timestamp_ns);
  if (relative_ == RelativeTimes::deltas) {
    delta_sum_ns_ += frame.timestamp_ns;
    frame.timestamp_ns = delta_sum_ns_;
  }
}

CandumpFile::RelativeTimes CandumpFile::look_ahead(std::int64_t first_ns) {
  std::string_view rest = reader_.buffered();
  std::int64_t previous = first_ns;
  CanFrame f;
  for (int n = 0; n < 4096 && !rest.empty(); ++n) {
    const std::size_t nl = rest.find('\n');
    const std::string_view line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view{} : rest.substr(nl + 1);
    const LineResult r = parse_candump_line(line, f);
    if (r.kind != LineKind::frame || !r.relative_time) continue;
    if (f.timestamp_ns < previous) return RelativeTimes::deltas;
    previous = f.timestamp_ns;
  }
  return RelativeTimes::offsets;
}

std::string CandumpFile::no_frame_error() const {
  if (counts_.frames > 0 || counts_.lines == 0) return {};
  // Worded as docs/interface.md gives it, "N lines" even for one.
  return reader_.name() + ": no candump frame in " + std::to_string(counts_.lines) + " lines";
}

}  // namespace toolpose::can
