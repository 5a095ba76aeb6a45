#pragma once
/// Small string helpers for flags and lists.

#include <string>
#include <vector>

namespace form2fit {

/// Splits "a,b,c" at commas, keeping empty items ("a,,b" gives "a", "", "b"; "" gives one "").
std::vector<std::string> SplitCommaList(const std::string& text);

/// `text` with every byte outside printable ASCII written as \xNN: file contents quoted in an
/// error message stay one line, and valid UTF-8 for JSON reports (`data check --json`).
std::string PrintableText(const std::string& text);

}  // namespace form2fit
