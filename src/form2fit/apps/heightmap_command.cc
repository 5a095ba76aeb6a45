#include <memory>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/apps/workspace_flags.h"
#include "form2fit/common/error.h"
#include "form2fit/perception/heightmap.h"

namespace form2fit::apps {
namespace {

struct HeightmapFlags {
  std::string frame;
  std::string out;
  int fill_radius = 3;
  double flying_step_mm = perception::HeightmapOptions{}.flying_pixel_step * 1e3;
  double shadow_reach_mm = perception::HeightmapOptions{}.shadow_reach * 1e3;
  WorkspaceFlags workspace;
};

// The perception path on captured files: the same function the simulated cell uses.
void HeightmapCommand(const HeightmapFlags& f) {
  const perception::RgbdFrame frame = perception::ReadRgbdFrame(f.frame);
  const geometry::Workspace ws(f.workspace.Config());
  perception::HeightmapOptions opt;
  opt.fill_radius = f.fill_radius;
  opt.flying_pixel_step = f.flying_step_mm * 1e-3;
  opt.shadow_reach = f.shadow_reach_mm * 1e-3;
  opt.Validate();
  const perception::Heightmap hm = perception::ComputeHeightmap(frame, ws, opt);
  std::filesystem::create_directories(f.out);
  perception::WriteHeightmap(f.out, "heightmap", hm);
  perception::WriteHeightmap(f.out, "kit", perception::KitHalf(hm, ws));
  perception::WriteHeightmap(f.out, "object", perception::ObjectHalf(hm, ws));
  double max_h = 0;
  cv::minMaxLoc(hm.height, nullptr, &max_h);
  fmt::print("wrote {}: heightmap {} x {} at {:.1f} mm cells (kit and object halves {} x {}), highest point {:.1f} mm\n", f.out, hm.rows(),
             hm.cols(), ws.pixel_size() * 1e3, hm.rows(), ws.half_cols(), max_h * 1e3);
  fmt::print("  sensor: {}\n",
             frame.sensor ? frame.sensor->name + " (camera.json declares its error model)" : std::string("not declared in camera.json"));
}

}  // namespace

void AddHeightmapCommand(CLI::App& app) {
  auto f = std::make_shared<HeightmapFlags>();
  CLI::App* cmd =
      app.add_subcommand("heightmap", "Grayscale + height heightmaps from captured RGB-D files (a real sensor's or scene render's)");
  cmd->add_option("--frame", f->frame,
                  "Folder with intensity.png (8-bit), depth.png (uint16) and camera.json (its depth_unit_m; 1 mm if absent)")
      ->required();
  cmd->add_option("--fill-radius", f->fill_radius, "Fill unseen cells from valid cells within this many cells")->capture_default_str();
  cmd->add_option("--flying-pixel-step-mm", f->flying_step_mm,
                  "Drop readings that lie between the two sides of a depth jump of at least this much (flying pixels; 0: keep all)")
      ->capture_default_str();
  cmd->add_option("--shadow-reach-mm", f->shadow_reach_mm,
                  "Fill a cell in the shadow of the sensor's projector or second camera (camera.json's sensor baseline) from the "
                  "seen surface up to this far beyond it, when lower (0: off)")
      ->capture_default_str();
  cmd->add_option("--out", f->out, "Output folder")->required();
  f->workspace.Add(cmd);
  cmd->callback([f] { HeightmapCommand(*f); });
}

}  // namespace form2fit::apps
