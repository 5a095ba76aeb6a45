// plan_heightmap MODEL HEIGHTMAP_DIR: one assembly step planned with form2fit's libraries.
// MODEL is a model folder or a shipped model's name (fruits, tape-runner, ...); HEIGHTMAP_DIR
// holds heightmap_gray.png and heightmap_depth.png (+ .json), as `form2fit heightmap` and
// `form2fit scene render` write them.

#include <cmath>
#include <cstdio>
#include <exception>

#include <fmt/format.h>

#include "form2fit/geometry/workspace.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/planner.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s MODEL HEIGHTMAP_DIR\n", argv[0]);
    return 2;
  }
  try {
    namespace f2f = form2fit;
    const f2f::nn::Model model = f2f::nn::Model::Load(argv[1]);
    const f2f::geometry::Workspace workspace;  // the cell's default grid, as the tool uses it
    const f2f::perception::Heightmap heightmap = f2f::perception::ReadHeightmap(argv[2], "heightmap");
    const f2f::planning::Plan plan = f2f::planning::PlanStep(model, heightmap, workspace);
    if (!plan.valid) {
      std::fprintf(stderr, "%s: no plan (no pick or place candidate)\n", argv[2]);
      return 1;
    }
    fmt::print("pick {:.1f} {:.1f} mm, place {:.1f} {:.1f} mm, turn {:.1f} deg\n", plan.p_W.x() * 1e3, plan.p_W.y() * 1e3,
               plan.q_W.x() * 1e3, plan.q_W.y() * 1e3, plan.theta * 180 / M_PI);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
