#include "toolpose/can/candump_file.hpp"

namespace toolpose::can {

CandumpFile::Event CandumpFile::next(Frame& frame) {
  std::string_view line;
  while (reader_.next(line)) {
    ++counts_.lines;
    if (line.empty() || line.front() != '(') {
      ++counts_.skipped;
      continue;
    }
    const LineResult r = parse_candump_line(line, frame);
    if (r.kind == LineKind::frame) {
      ++counts_.frames;
      return Event::frame;
    }
    ++counts_.malformed;
    error_ = r.kind == LineKind::malformed ? r.error : "not a frame";
    return Event::malformed;
  }
  return Event::end;
}

}  // namespace toolpose::can
