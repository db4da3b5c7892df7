// libFuzzer: the PostgreSQL spool's segment reader (docs/interface.md, "PostgreSQL"), which reads
// files a power cut may have left half-written. Any bytes read as whole records and a torn
// tail, never a crash; what was read writes again to a segment that reads back the same, whole.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "toolpose/service/spool.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace toolpose::service;
  const SpoolSegment s =
      parse_spool_segment(std::string_view(reinterpret_cast<const char*>(data), size));
  if (s.bytes != size) std::abort();
  std::string again(kSpoolHeader);
  if (s.run) again += spool_run_record(*s.run);
  for (const SpoolBatch& b : s.batches) again += spool_batch_record(b);
  const SpoolSegment back = parse_spool_segment(again);
  if (back.torn || back.run.has_value() != s.run.has_value()) std::abort();
  if (s.run && (back.run->run != s.run->run || back.run->label != s.run->label ||
                back.run->machine_document != s.run->machine_document)) {
    std::abort();
  }
  if (back.batches.size() != s.batches.size()) std::abort();
  for (std::size_t i = 0; i < s.batches.size(); ++i) {
    const SpoolBatch& a = s.batches[i];
    const SpoolBatch& b = back.batches[i];
    if (a.rows != b.rows || a.days != b.days || a.poses != b.poses || a.last_ns != b.last_ns) {
      std::abort();
    }
  }
  return 0;
}
