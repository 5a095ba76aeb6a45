// The plan command's input: a heightmap folder (HEIGHTMAP/heightmap_gray.png,
// heightmap_depth.png, heightmap_depth.json) of an unpacked folder (fuzz_files.h) through
// perception::ReadHeightmap and planning::PlanStep with the model in $FORM2FIT_FUZZ_MODEL (a
// small one, scripts/fuzz.sh makes it with form2fit_fuzz_pack --tiny-model), both planners.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "form2fit/common/error.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/planning/planner.h"
#include "fuzz_files.h"

namespace {
std::unique_ptr<form2fit::nn::Model> model;
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = std::getenv("FORM2FIT_FUZZ_MODEL");
  if (!dir || !*dir) {
    std::fprintf(stderr, "plan_fuzz: set FORM2FIT_FUZZ_MODEL to a model folder (scripts/fuzz.sh makes one)\n");
    std::exit(2);
  }
  form2fit::nn::SetThreads(1);
  model = std::make_unique<form2fit::nn::Model>(form2fit::nn::Model::Load(dir));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static form2fit::fuzz::ScratchDir scratch("plan");
  const auto& dir = scratch.Fresh();
  form2fit::fuzz::UnpackFiles(data, size, dir);
  try {
    const form2fit::perception::Heightmap hm = form2fit::perception::ReadHeightmap(dir, "heightmap");
    const form2fit::geometry::Workspace ws(model->info().workspace);
    // Both planners, by the input's length (any bit of it would do; this one mutates too).
    auto options = form2fit::planning::PlannerPreset(size % 2 ? "paper" : "full");
    // The untrained model's maps are flat, so the threshold rule would make every cell a
    // candidate (5 s an input under the sanitizers): a fixed count keeps an input well under the
    // hang limit and runs the same code.
    options.top_k = 8;
    options.pick_top_k = 4;
    (void)form2fit::planning::PlanStep(*model, hm, ws, options);
  } catch (const form2fit::InputError&) {
  }
  return 0;
}
