#pragma once
/// UTC ISO 8601 times with microseconds, as every toolpose interface prints them:
/// `2025-12-06T05:46:40.000125Z` (nanoseconds are truncated, like candump's microseconds).

#include <cstdint>
#include <span>
#include <string>

namespace toolpose::can {

inline constexpr std::size_t kIsoTimeLength = 27;

/// Writes the time of `ns` since the Unix epoch into `out` (at least kIsoTimeLength chars).
std::size_t format_iso_time(std::int64_t ns, std::span<char> out);

std::string iso_time(std::int64_t ns);

/// A JSON time value: `"2025-12-06T05:46:40.000125Z"` with its quotes, or `null` for a frame
/// without time (kNoTimestamp).
void append_json_time(std::string& out, std::int64_t ns);
/// A JSON `timestamp_ns` value: the integer, or `null` for kNoTimestamp.
void append_json_timestamp(std::string& out, std::int64_t ns);

}  // namespace toolpose::can
