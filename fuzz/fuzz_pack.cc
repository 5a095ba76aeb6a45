// form2fit_fuzz_pack: seeds for the fuzz targets from folders the tool wrote (scripts/fuzz.sh).
//
//   form2fit_fuzz_pack pack DIR OUT               DIR packed into one input (fuzz_files.h)
//   form2fit_fuzz_pack tiny-model DATASET OUT     a model with 2-channel networks trained 2 steps
//                                                 on DATASET (the plan target's model; its files
//                                                 are small enough to be model seeds)
//   form2fit_fuzz_pack small-frame FRAME OUT COLS a camera frame scaled down to COLS columns,
//                                                 intrinsics scaled with it (frame seeds that
//                                                 fuzz at thousands of inputs a second)
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/nn/options.h"
#include "form2fit/nn/trainer.h"
#include "form2fit/perception/pinhole_camera.h"
#include "fuzz_files.h"

namespace fs = std::filesystem;
using namespace form2fit;

namespace {

void Pack(const fs::path& dir, const fs::path& out) {
  const std::string pack = fuzz::PackFiles(dir);
  std::ofstream(out, std::ios::binary).write(pack.data(), std::streamsize(pack.size()));
}

void TinyModel(const fs::path& dataset, const fs::path& out) {
  nn::TrainConfig cfg;
  cfg.data = {dataset};
  cfg.out = out;
  cfg.network = nn::ProfileNetworkOptions("cpu");
  cfg.network.base_channels = 2;
  cfg.network.descriptor_dim = 4;
  cfg.train = nn::ProfileTrainOptions("cpu");
  cfg.train.steps = 2;
  cfg.train.batch = 1;
  cfg.progress = false;
  nn::Train(cfg);
}

void SmallFrame(const fs::path& in, const fs::path& out, int cols) {
  perception::RgbdFrame frame = perception::ReadRgbdFrame(in);
  const double s = double(cols) / frame.camera.width;
  const int rows = int(std::lround(frame.camera.height * s));
  cv::resize(frame.intensity, frame.intensity, cv::Size(cols, rows), 0, 0, cv::INTER_AREA);
  cv::resize(frame.depth, frame.depth, cv::Size(cols, rows), 0, 0, cv::INTER_NEAREST);
  frame.camera.width = cols;
  frame.camera.height = rows;
  frame.camera.fx *= s;
  frame.camera.fy *= s;
  frame.camera.cx = (frame.camera.cx + 0.5) * s - 0.5;  // pixel centres at integers
  frame.camera.cy = (frame.camera.cy + 0.5) * s - 0.5;
  perception::WriteRgbdFrame(out, frame);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string usage = "usage: form2fit_fuzz_pack pack DIR OUT | tiny-model DATASET OUT | small-frame FRAME OUT COLS";
  try {
    const std::string cmd = argc > 1 ? argv[1] : "";
    if (cmd == "pack" && argc == 4) {
      Pack(argv[2], argv[3]);
    } else if (cmd == "tiny-model" && argc == 4) {
      TinyModel(argv[2], argv[3]);
    } else if (cmd == "small-frame" && argc == 5) {
      SmallFrame(argv[2], argv[3], std::stoi(argv[4]));
    } else {
      std::fprintf(stderr, "%s\n", usage.c_str());
      return 2;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "form2fit_fuzz_pack: %s\n", e.what());
    return 1;
  }
  return 0;
}
