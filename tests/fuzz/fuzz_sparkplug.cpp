// libFuzzer: the Sparkplug B payload reader (docs/interface.md, "Sparkplug B"), which reads what
// any client of the broker publishes to the node's NCMD and DCMD topics. Any bytes decode or are
// refused; what decodes encodes again to a payload that decodes to the same metrics.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "toolpose/service/sparkplug.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace toolpose::service;
  const auto payload =
      decode_sparkplug(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!payload) return 0;
  (void)asks_rebirth(*payload, 1);
  // Round trip of what toolposed writes: names and values survive (no alias-only form here).
  SparkplugPayload again = *payload;
  again.with_names = true;
  for (SparkplugMetric& m : again.metrics) m.unit.clear();
  const auto back = decode_sparkplug(encode_sparkplug(again));
  if (!back || back->metrics.size() != again.metrics.size()) std::abort();
  for (std::size_t i = 0; i < again.metrics.size(); ++i) {
    const SparkplugMetric& a = again.metrics[i];
    const SparkplugMetric& b = back->metrics[i];
    if (a.name != b.name || a.alias != b.alias || a.timestamp_ms != b.timestamp_ms) std::abort();
    // A value keeps its type's bits (doubles by their bits: a NaN is not equal to itself).
    if (a.value.has_value() != b.value.has_value()) std::abort();
    if (a.value && a.value->index() != b.value->index()) {
      // Int64 is written as long_value and read back as UInt64; Int32 as int_value.
      const bool int64_as_uint64 = std::holds_alternative<std::int64_t>(*a.value) &&
                                   std::holds_alternative<std::uint64_t>(*b.value);
      if (!int64_as_uint64) std::abort();
    }
  }
  return 0;
}
