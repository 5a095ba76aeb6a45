#pragma once
/// Small string helpers for flags and lists.

#include <string>
#include <vector>

namespace form2fit {

/// Splits "a,b,c" at commas, keeping empty items ("a,,b" gives "a", "", "b"; "" gives one "").
std::vector<std::string> SplitCommaList(const std::string& text);

}  // namespace form2fit
