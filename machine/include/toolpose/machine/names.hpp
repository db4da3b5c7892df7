#pragma once
/// Names a user may have mistyped: how far one is from another, for "closest" hints in errors.

#include <cstddef>
#include <string_view>

namespace toolpose::machine {

/// Levenshtein distance, ASCII case-insensitive.
std::size_t edit_distance(std::string_view a, std::string_view b);

}  // namespace toolpose::machine
