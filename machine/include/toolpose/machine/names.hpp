#pragma once
/// Names a user may have mistyped: how far one is from another, for "closest" hints in errors.

#include <cstddef>
#include <string>
#include <string_view>

namespace toolpose::machine {

/// Levenshtein distance, ASCII case-insensitive.
std::size_t edit_distance(std::string_view a, std::string_view b);

/// " (did you mean 'replay'?)" when one of the comma-separated `names` is within two edits of
/// `word`, else "".
std::string closest_word(std::string_view word, std::string_view names);

}  // namespace toolpose::machine
