#pragma once
/// The inspector's page (src/form2fit/inspect/assets/: index.html, inspect.js, inspect.css),
/// compiled into the binary by cmake/embed_assets.cmake: no CDN, nothing read from disk.

#include <string_view>
#include <vector>

namespace form2fit::inspect {

struct Asset {
  std::string_view name;   ///< file name in assets/ ("index.html").
  std::string_view bytes;  ///< its content.
};

/// The asset of that file name, or nullptr.
const Asset* FindAsset(std::string_view name);
/// Every asset's name.
std::vector<std::string_view> AssetNames();

}  // namespace form2fit::inspect
