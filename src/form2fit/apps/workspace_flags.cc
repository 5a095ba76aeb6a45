#include "form2fit/apps/workspace_flags.h"

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::apps {

void WorkspaceFlags::Add(CLI::App* app) {
  options_.push_back(
      app->add_option("--pixel-size-mm", pixel_size_mm_,
                      "Heightmap cell edge; the grid covers the same 720 x 928 mm table (a model's grid when a model is given)")
          ->capture_default_str());
}

bool WorkspaceFlags::Given() const {
  for (const CLI::Option* o : options_)
    if (o->count() > 0) return true;
  return false;
}

geometry::WorkspaceConfig WorkspaceFlags::Config() const {
  if (!Given()) return {};
  return geometry::WorkspaceAtPixelSize(pixel_size_mm_ * 1e-3);
}

geometry::WorkspaceConfig WorkspaceFlags::ForModel(const nn::ModelInfo& model, const std::string& model_dir) const {
  if (Given() && !geometry::SameGrid(Config(), model.workspace))
    throw InputError(fmt::format("--pixel-size-mm: {} was trained on {}; plans with it run on that grid", model_dir,
                                 geometry::DescribeGrid(model.workspace)));
  return model.workspace;
}

}  // namespace form2fit::apps
