#pragma once
/// The one rule for every rate a user gives (docs/interface.md, "Rates"): a rate in Hz
/// (max_rate_hz, --mqtt-rate-hz, --shdr-rate-hz) or a replay speed factor (--rate) is 0 (every
/// pose, or as fast as possible) or a finite number from kMinRate to kMaxRate.

#include <optional>
#include <string>
#include <string_view>

namespace toolpose::machine {

inline constexpr double kMinRate = 0.001;
inline constexpr double kMaxRate = 1e6;

/// The rate `text` spells, or nullopt when it is not a number, not finite, negative, or outside
/// {0} ∪ [kMinRate, kMaxRate]. The whole text must be the number.
std::optional<double> parse_rate(std::string_view text);

/// True for 0 and for finite values in [kMinRate, kMaxRate].
bool valid_rate(double value);

/// "'TEXT' is not a rate: give 0 (ZERO_MEANS) or a number from 0.001 to 1000000".
std::string rate_reason(std::string_view text, std::string_view zero_means);

/// "NAME: " and rate_reason().
std::string rate_error(std::string_view name, std::string_view text, std::string_view zero_means);

}  // namespace toolpose::machine
