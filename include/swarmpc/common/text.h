// Small text helpers shared by the parsers and the command line ("did you mean" hints).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace swarmpc {

/// Levenshtein distance between `a` and `b`. O(|a| |b|).
int EditDistance(std::string_view a, std::string_view b);

/// The entry of `names` nearest to `word` by `EditDistance` (the first of equals) when it is at
/// most `max_distance` edits away, else "".
std::string NearestName(std::string_view word, const std::vector<std::string>& names,
                        int max_distance);

}  // namespace swarmpc
