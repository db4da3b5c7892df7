#include "input.hpp"

namespace toolpose::tools {

void MalformedReport::report(std::uint64_t line, std::string_view reason) {
  ++count_;
  const std::string message = file_ + ":" + std::to_string(line) + ": " + std::string(reason);
  if (strict_) throw StrictError(message);
  if (count_ <= kShown) err_ << message << '\n';
}

void MalformedReport::finish(const can::LineCounts& counts) {
  if (counts.lines == 0) err_ << file_ << ": empty\n";  // not an error, but never silent
  if (count_ > kShown) err_ << file_ << ": " << (count_ - kShown) << " more malformed lines\n";
  if (counts.skipped + counts.malformed > kFew && counts.frames > 0) {
    err_ << file_ << ": " << counts.frames << " of " << counts.lines << " lines read as frames, "
         << counts.skipped << " skipped (blank, # comments, candump notices), " << counts.malformed
         << " malformed\n";
  }
}

}  // namespace toolpose::tools
