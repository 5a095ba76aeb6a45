#include "form2fit/data/dataset_reader.h"

#include "form2fit/common/error.h"
#include "form2fit/data/dataset_format.h"

namespace form2fit::data {

namespace fs = std::filesystem;
using format::ParseSplit;
using format::ManifestContents;
using format::ValidateManifest;
using format::StepRead;
using format::ReadStepFolder;
using format::JoinProblems;

DatasetReader::DatasetReader(const fs::path& dir) : dir_(dir) {
  const fs::path path = dir / "manifest.json";
  manifest_ = ReadJsonFile(path);
  const ManifestContents mc = ValidateManifest(manifest_, path.string());
  workspace_ = mc.workspace;
  change_mask_ = mc.change_mask;
}

std::vector<std::pair<int, int>> DatasetReader::Steps(std::optional<Split> split) const {
  std::vector<std::pair<int, int>> out;
  for (const Json& s : manifest_.at("sequences")) {
    const int id = s.at("id").get<int>();
    const Split sp = ParseSplit(JsonField(s.at("split"), "manifest.json", "split"));
    if (split && sp != *split) continue;
    for (int k = 0; k < s.at("steps").get<int>(); ++k) out.emplace_back(id, k);
  }
  return out;
}

StepSample DatasetReader::ReadStep(int sequence, int step) const {
  Split split = SplitOf(sequence);
  for (const Json& s : manifest_.at("sequences"))
    if (s.at("id").get<int>() == sequence) split = ParseSplit(JsonField(s.at("split"), "manifest.json", "split"));
  std::vector<std::string> problems;
  StepRead r = ReadStepFolder(dir_, ManifestContents{workspace_, change_mask_}, sequence, step, split, problems);
  if (!problems.empty() || !r.sample) throw InputError(JoinProblems(problems));
  return std::move(*r.sample);
}

}  // namespace form2fit::data
