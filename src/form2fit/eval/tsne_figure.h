#pragma once
/// `eval tsne`, the paper's Feature Visualization (Fig. "t-SNE"): each object of the given kits,
/// alone on the object half at several turns, through the matching network; the descriptors of
/// its pixels reduced to 3D by t-SNE and shown as RGB on the object. Same colours at the same
/// points of equally turned objects mean spatial correspondence; different colours for different
/// turns mean the descriptors encode rotation; different colours per object, identity.

#include <filesystem>
#include <vector>

#include "form2fit/common/json.h"
#include "form2fit/eval/tsne.h"
#include "form2fit/nn/model.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/sim/sim_camera.h"

namespace form2fit::eval {

struct TsneFigureOptions {
  int rotations = 4;         ///< turns per object, evenly spaced from a random start.
  int max_points = 2000;     ///< t-SNE runs on at most this many pixels; the rest take the colour
                             ///< of their nearest embedded descriptor.
  int panel_pixels = 32;     ///< side of each object's panel, network pixels.
  int zoom = 5;              ///< picture pixels per network pixel.
  uint64_t seed = 0;
  TsneOptions tsne;
  sim::SimCameraOptions camera;
};

/// Writes OUT/tsne.png (rows: objects, columns: turns), OUT/tsne_points.csv (kit, object, turn,
/// network row and column, the three embedding coordinates, RGB) and returns the JSON summary
/// (points, embedded points, KL divergence, configuration, commit), also written to OUT/tsne.json.
/// @throws InputError if the model has no matching network or there are too few pixels.
Json MakeTsneFigure(const nn::Model& model, const std::string& model_dir, const std::vector<kits::KitModel>& kits,
                    const std::filesystem::path& out, const TsneFigureOptions& options = {});

}  // namespace form2fit::eval
