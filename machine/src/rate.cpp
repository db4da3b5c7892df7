#include "toolpose/machine/rate.hpp"

#include <cmath>
#include <cstdlib>

namespace toolpose::machine {

bool valid_rate(double value) {
  return value == 0 || (std::isfinite(value) && value >= kMinRate && value <= kMaxRate);
}

std::optional<double> parse_rate(std::string_view text) {
  const std::string s(text);  // strtod needs the terminating NUL
  // Decimal numbers only: strtod would also take blanks, hex floats, "inf" and "nan".
  if (s.empty() || s.find_first_not_of("0123456789.eE+-") != std::string::npos) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !valid_rate(v)) return std::nullopt;
  return v;
}

std::string rate_reason(std::string_view text, std::string_view zero_means) {
  return "'" + std::string(text) + "' is not a rate: give 0 (" + std::string(zero_means) +
         ") or a number from 0.001 to 1000000";
}

std::string rate_error(std::string_view name, std::string_view text, std::string_view zero_means) {
  return std::string(name) + ": " + rate_reason(text, zero_means);
}

}  // namespace toolpose::machine
