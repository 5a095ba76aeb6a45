// Dataset folders (docs/DATASET.md): the manifest, sequences and step files of an unpacked folder
// (fuzz_files.h) through what reads them: data::DatasetReader and every step it lists, `data
// check` (data::CheckDataset, which lists problems and must never throw) and the trainers' reader
// (nn::LoadTrainingSet). The trainers' rejections must be InputErrors.
#include <cstdint>
#include <exception>

#include "form2fit/common/error.h"
#include "form2fit/data/dataset_check.h"
#include "form2fit/data/dataset_reader.h"
#include "form2fit/nn/training_data.h"
#include "fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static form2fit::fuzz::ScratchDir scratch("dataset");
  const auto& dir = scratch.Fresh();
  form2fit::fuzz::UnpackFiles(data, size, dir);
  try {
    const form2fit::data::DatasetReader reader(dir);
    for (const auto& [sequence, step] : reader.Steps()) {
      try {
        (void)reader.ReadStep(sequence, step);
      } catch (const form2fit::InputError&) {
      }
    }
  } catch (const form2fit::InputError&) {
  }
  (void)form2fit::data::CheckDataset(dir).ToJson().dump();  // no try: it reports, never throws
  try {
    (void)form2fit::nn::LoadTrainingSet({dir}, 1);
  } catch (const form2fit::InputError&) {
  }
  return 0;
}
