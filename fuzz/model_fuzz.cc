// Model folders (docs/NETWORKS.md): MODEL/model.json and the weight files it lists, of an
// unpacked folder (fuzz_files.h), through nn::Model::Load, which every command with --model calls.
#include <cstdint>

#include "form2fit/common/error.h"
#include "form2fit/nn/model.h"
#include "fuzz_files.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  form2fit::nn::SetThreads(1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static form2fit::fuzz::ScratchDir scratch("model");
  const auto& dir = scratch.Fresh();
  form2fit::fuzz::UnpackFiles(data, size, dir);
  try {
    const form2fit::nn::Model model = form2fit::nn::Model::Load(dir);
    (void)model.info().json.dump();
  } catch (const form2fit::InputError&) {
  }
  return 0;
}
