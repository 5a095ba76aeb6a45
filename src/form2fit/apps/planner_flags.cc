#include "form2fit/apps/planner_flags.h"

#include <fmt/format.h>

#include "form2fit/common/error.h"

namespace form2fit::apps {

void PlannerFlags::Add(CLI::App* app, bool all) {
  app->add_option("--planner", planner_,
                  "paper: the paper's planner alone (networks + pick x place x rotation search); full: with this project's pose fit, "
                  "shape fit and flat picks")
      ->capture_default_str();
  if (!all) return;
  const planning::PlannerOptions d = planning::PlannerPreset("full");
  flat_radius_mm_ = d.pick_flat_radius * 1e3;
  shape_margin_mm_ = d.shape.turn_margin * 1e3;
  half_turn_margin_mm_ = d.shape.half_turn_margin * 1e3;
  auto add = [&](CLI::Option* option, std::function<void(planning::PlannerOptions&)> apply) { overrides_.emplace_back(option, std::move(apply)); };
  add(app->add_option("--top-k", given_.top_k, "Planner: the k best candidates per map (default: all above --threshold of the maximum)"),
      [this](planning::PlannerOptions& o) { o.top_k = given_.top_k; });
  add(app->add_option("--pick-top-k", given_.pick_top_k, fmt::format("Planner: the k best pick candidates (default {}; 0: the rule for picks too)", d.pick_top_k)),
      [this](planning::PlannerOptions& o) { o.pick_top_k = given_.pick_top_k; });
  add(app->add_option("--threshold", given_.threshold_fraction,
                      fmt::format("Planner: candidates above this fraction of each map's maximum (default {})", d.threshold_fraction)),
      [this](planning::PlannerOptions& o) { o.threshold_fraction = given_.threshold_fraction; });
  add(app->add_option("--patch-radius", given_.patch_radius,
                      fmt::format("Planner: pair distance over offsets {{-r,0,r}}^2 network pixels (default {}; 0: single pixels)", d.patch_radius)),
      [this](planning::PlannerOptions& o) { o.patch_radius = given_.patch_radius; });
  patch_radius_mm_ = d.object_patch_radius * 1e3;
  add(app->add_option("--object-patch-radius-mm", patch_radius_mm_,
                      fmt::format("Planner: pair distance over the object's own pixels within this radius (default {} mm; 0: the "
                                  "--patch-radius grid)",
                                  d.object_patch_radius * 1e3)),
      [this](planning::PlannerOptions& o) { o.object_patch_radius = patch_radius_mm_ * 1e-3; });
  add(app->add_flag("--sub-bin-turn,!--no-sub-bin-turn", given_.sub_bin_turn,
                    "Planner: the turn between rotation bins from the neighbouring bins' distances (default: on)"),
      [this](planning::PlannerOptions& o) { o.sub_bin_turn = given_.sub_bin_turn; });
  add(app->add_flag("--sub-pixel-place,!--no-sub-pixel-place", given_.sub_pixel_place,
                    "Planner: the place between network pixels from the neighbouring pixels' distances (default: on)"),
      [this](planning::PlannerOptions& o) { o.sub_pixel_place = given_.sub_pixel_place; });
  add(app->add_flag("--fine-search,!--no-fine-search", given_.fine_search,
                    "Planner: the best pair refined on interpolated descriptors: its place on a continuous grid, its turn from the "
                    "neighbouring rotations refined alike (default: off)"),
      [this](planning::PlannerOptions& o) { o.fine_search = given_.fine_search; });
  add(app->add_flag("--pose-fit,!--no-pose-fit", given_.pose_fit, "Planner: a whole-object pose fit against the hole decides theta and q (full: on)"),
      [this](planning::PlannerOptions& o) { o.pose_fit = given_.pose_fit; });
  pose_fit_max_turn_deg_ = d.pose_fit_max_turn * 180 / M_PI;
  add(app->add_option("--pose-fit-max-turn-deg", pose_fit_max_turn_deg_,
                      fmt::format("Planner: the pose fit is taken only when it turns the object at most this far from the descriptors' "
                                  "turn (default {:g}; 180: always)",
                                  pose_fit_max_turn_deg_)),
      [this](planning::PlannerOptions& o) { o.pose_fit_max_turn = pose_fit_max_turn_deg_ * M_PI / 180; });
  add(app->add_flag("--shape-fit,!--no-shape-fit", given_.shape_fit, "Planner finish: the footprint nudged to sit deepest in the kit's recess (full: on)"),
      [this](planning::PlannerOptions& o) { o.shape_fit = given_.shape_fit; });
  add(app->add_option("--pick-flat-radius-mm", flat_radius_mm_,
                      fmt::format("Planner: picks only where the top is flat over this radius (full: {} mm; 0: off)", d.pick_flat_radius * 1e3)),
      [this](planning::PlannerOptions& o) { o.pick_flat_radius = flat_radius_mm_ * 1e-3; });
  flat_fallback_radius_mm_ = d.pick_flat_fallback_radius * 1e3;
  add(app->add_option("--pick-flat-fallback-radius-mm", flat_fallback_radius_mm_,
                      fmt::format("Planner: when no pick is flat over --pick-flat-radius-mm, over this smaller radius (full: {:g} mm; 0: none)",
                                  flat_fallback_radius_mm_)),
      [this](planning::PlannerOptions& o) { o.pick_flat_fallback_radius = flat_fallback_radius_mm_ * 1e-3; });
  add(app->add_option("--shape-margin-mm", shape_margin_mm_, fmt::format("Planner finish: another turn must fit better by this much (default {} mm)", shape_margin_mm_)),
      [this](planning::PlannerOptions& o) { o.shape.turn_margin = shape_margin_mm_ * 1e-3; });
  add(app->add_option("--shape-half-turn-margin-mm", half_turn_margin_mm_,
                      fmt::format("Planner finish: the half turn must fit better by this much (default {} mm)", half_turn_margin_mm_)),
      [this](planning::PlannerOptions& o) { o.shape.half_turn_margin = half_turn_margin_mm_ * 1e-3; });
  add(app->add_option("--shape-min-hole", given_.shape.min_hole,
                      "Planner finish: other turns only where the hole has at least this many cells per footprint cell (default 0: off)"),
      [this](planning::PlannerOptions& o) { o.shape.min_hole = given_.shape.min_hole; });
  add(app->add_option("--shape-max-hole", given_.shape.max_hole,
                      fmt::format("Planner finish: other turns only where the hole has fewer than this many cells per footprint cell (default {:g}; 0: no bound)",
                                  d.shape.max_hole)),
      [this](planning::PlannerOptions& o) { o.shape.max_hole = given_.shape.max_hole; });
  add(app->add_option("--shape-turns", given_.shape.turns,
                      fmt::format("Planner finish: also tries the other of N evenly spaced turns (default {}; 2: the half turn; 1: none)", d.shape.turns)),
      [this](planning::PlannerOptions& o) { o.shape.turns = given_.shape.turns; });
}

planning::PlannerOptions PlannerFlags::Options() const {
  planning::PlannerOptions o = planning::PlannerPreset(planner_);
  for (const auto& [option, apply] : overrides_)
    if (option->count() > 0) apply(o);
  o.Validate();
  return o;
}

std::string SensorFlagHelp() {
  return "Depth sensor: ideal (no errors, for debugging), structured-light (industrial scanner, the default), stereo (active-stereo "
         "RGB-D), or a FILE.json (docs/SENSORS.md)";
}

}  // namespace form2fit::apps
