#pragma once
/// The heightmap grid's flag, declared once for every command that makes heightmaps or plans:
/// `--pixel-size-mm` sets the cell edge of a grid over the same table (geometry::
/// WorkspaceAtPixelSize). A command with a model runs on the model's grid (nn::ModelInfo::
/// workspace), and the flag, when given, must agree with it.

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "form2fit/geometry/workspace.h"
#include "form2fit/nn/model.h"

namespace form2fit::apps {

class WorkspaceFlags {
 public:
  /// Declares --pixel-size-mm on `app` (on several subcommands of one command too: one runs).
  void Add(CLI::App* app);
  /// The grid the flags ask for (the default grid without them). @throws InputError on a bad size.
  geometry::WorkspaceConfig Config() const;
  /// The model's grid. @throws InputError when --pixel-size-mm was given and differs from it.
  geometry::WorkspaceConfig ForModel(const nn::ModelInfo& model, const std::string& model_dir) const;
  /// Whether --pixel-size-mm was given.
  bool Given() const;

 private:
  double pixel_size_mm_ = geometry::WorkspaceConfig{}.pixel_size * 1e3;
  std::vector<CLI::Option*> options_;
};

}  // namespace form2fit::apps
