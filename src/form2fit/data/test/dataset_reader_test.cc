#include "form2fit/data/dataset_reader.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/data/dataset_check.h"
#include "form2fit/perception/image_io.h"
#include "form2fit/data/test/test_datasets.h"

namespace form2fit::data {
namespace {

using namespace testing;  // NOLINT(build/namespaces): the shared test dataset
using perception::testing::Contains;
using perception::testing::MessageOf;
using perception::testing::TempDir;

TEST(Dataset, WrittenDatasetReadsBackEveryField) {
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  WriteDataset(dir);
  const geometry::Workspace ws;
  const auto seqs = AllSequences(ws);

  const DatasetReader reader(dir);
  const Json& m = reader.manifest();
  EXPECT_EQ(m.at("format"), "form2fit-dataset");
  EXPECT_EQ(m.at("version"), kDatasetVersion);
  EXPECT_EQ(m.at("kit"), "test_kit");
  EXPECT_EQ(m.at("kit_file"), "kits/test_kit.json");
  EXPECT_EQ(m.at("seed"), 7u);
  EXPECT_EQ(m.at("camera"), Info().camera);
  EXPECT_EQ(m.at("kit_pose"), Info().kit_pose);
  EXPECT_DOUBLE_EQ(m.at("workspace").at("pixel_size_mm").get<double>(), 2.0);
  EXPECT_EQ(reader.workspace().rows(), ws.rows());
  EXPECT_EQ(reader.workspace().cols(), ws.cols());
  ASSERT_EQ(m.at("sequences").size(), 2u);
  for (int s = 0; s < 2; ++s) {
    const Json& e = m.at("sequences")[s];
    EXPECT_EQ(e.at("id"), s);
    EXPECT_EQ(e.at("dir"), s == 0 ? "seq_000000" : "seq_000001");
    EXPECT_EQ(e.at("steps"), 2);
    EXPECT_EQ(e.at("split"), "train");
    EXPECT_EQ(e.at("complete"), true);
    const Json seq = ReadJsonFile(dir / e.at("dir").get<std::string>() / "sequence.json");
    EXPECT_EQ(seq.at("seed"), 1000 + s) << "the collector's seed from `extra`";
    EXPECT_EQ(seq.at("extra").at("note"), "x");
    EXPECT_EQ(seq.at("complete"), true);
    EXPECT_EQ(seq.at("suction_attempts"), 3 + s);
    EXPECT_EQ(seq.at("suction_successes"), 2);
    EXPECT_EQ(seq.at("rewind").at("reset_by_rewind"), s == 0);
    EXPECT_EQ(seq.at("rewind").at("corrections"), s == 0 ? 0 : 1);
  }
  const std::vector<std::pair<int, int>> all = {{0, 0}, {0, 1}, {1, 0}, {1, 1}};
  EXPECT_EQ(reader.Steps(), all);
  EXPECT_EQ(reader.Steps(Split::kTrain), all);
  EXPECT_TRUE(reader.Steps(Split::kTest).empty());

  for (const auto& [s, k] : all) {
    SCOPED_TRACE(fmt::format("sequence {} step {}", s, k));
    const StepRecord& want = seqs[s][k];
    const StepSample got = reader.ReadStep(s, k);
    EXPECT_EQ(got.sequence, s);
    EXPECT_EQ(got.step, k);
    EXPECT_EQ(got.split, Split::kTrain);
    EXPECT_EQ(got.dir, dir / fmt::format("seq_{:06d}", s) / fmt::format("step_{:02d}", k));
    for (auto [w, g] : {std::pair{&want.step.before, &got.record.step.before}, std::pair{&want.step.after, &got.record.step.after}}) {
      EXPECT_EQ(cv::countNonZero(w->gray != g->gray), 0);
      EXPECT_LE(cv::norm(w->height, g->height, cv::NORM_INF), kHeightTolerance);
    }
    EXPECT_EQ(got.record.step.p_rc, want.step.p_rc);
    EXPECT_EQ(got.record.step.q_rc, want.step.q_rc);
    EXPECT_EQ(got.record.step.theta, want.step.theta);
    EXPECT_EQ(got.record.step.failed_rc, want.step.failed_rc);
    EXPECT_TRUE(got.record.p_W.isApprox(want.p_W, kMmRoundTrip));
    EXPECT_TRUE(got.record.q_W.isApprox(want.q_W, kMmRoundTrip));
    EXPECT_EQ(got.record.truth.object, want.truth.object);
    EXPECT_EQ(got.record.truth.poses, want.truth.poses);
    EXPECT_EQ(cv::countNonZero(got.record.truth.labels_before != want.truth.labels_before), 0);
    EXPECT_EQ(cv::countNonZero(got.record.truth.labels_after != want.truth.labels_after), 0);
    ExpectSameLabels(got.labels, TimeReversalLabels(want.step, ws));
    EXPECT_FALSE(got.labels.correspondences.empty());
    const Json sj = ReadJsonFile(got.dir / "step.json");
    EXPECT_EQ(sj.at("kit"), "test_kit");
    EXPECT_EQ(sj.at("seed"), 7u);
    EXPECT_DOUBLE_EQ(sj.at("action").at("theta_deg").get<double>(), k == 0 ? 90.0 : 0.0);
    EXPECT_EQ(sj.at("labels").at("correspondences"), got.labels.correspondences.size());
    EXPECT_EQ(sj.at("labels").at("suction_kit").size(), want.step.failed_rc.size() + 1);
  }
}

// Heights off the millimetre grid (every raised cell 0.34 mm higher: a 25.34 mm plate, a 10.34 mm
// floor) are stored to 0.1 mm with the unit beside them, and the labels the writer computed are the
// ones the reader recomputes.
TEST(Dataset, StepsKeepATenthOfAMillimetreAndTheirLabelsReadBackUnchanged) {
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  const geometry::Workspace ws;
  std::vector<StepRecord> seq = Sequence(ws, 200, 300);
  for (StepRecord& r : seq)
    for (Heightmap* hm : {&r.step.before, &r.step.after}) cv::add(hm->height, cv::Scalar(0.00034), hm->height, hm->height > 0);
  {
    DatasetWriter writer(dir, Info(), false);
    for (int k = 0; k < 2; ++k) writer.WriteStep(0, k, seq[k]);
  }
  const DatasetReader reader(dir);
  EXPECT_EQ(reader.manifest().at("version"), 2);
  for (int k = 0; k < 2; ++k) {
    SCOPED_TRACE(fmt::format("step {}", k));
    StepSample got;
    ASSERT_NO_THROW(got = reader.ReadStep(0, k)) << "the stored masks equal the recomputed ones";
    EXPECT_LE(cv::norm(seq[k].step.before.height, got.record.step.before.height, cv::NORM_INF), kHalfCountTolerance);
    EXPECT_LE(cv::norm(seq[k].step.after.height, got.record.step.after.height, cv::NORM_INF), kHalfCountTolerance);
    for (const char* prefix : {"before", "after"})
      EXPECT_EQ(ReadJsonFile(got.dir / (std::string(prefix) + "_depth.json")).at("depth_unit_m").get<double>(), 0.0001);
    DisassemblyStep written = seq[k].step;
    written.before = perception::QuantiseHeightmap(seq[k].step.before, "before_depth.png");
    written.after = perception::QuantiseHeightmap(seq[k].step.after, "after_depth.png");
    ExpectSameLabels(got.labels, TimeReversalLabels(written, ws));
  }
}

// A dataset an older form2fit wrote: version 1, heights in whole millimetres, no unit files.
TEST(Dataset, AVersionOneDatasetInWholeMillimetresStillReads) {
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  WriteDataset(dir);
  Json manifest = ReadJsonFile(dir / "manifest.json");
  manifest["version"] = 1;
  WriteJsonFile(dir / "manifest.json", manifest);
  std::vector<fs::path> depth_pngs;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename() == "before_depth.png" || e.path().filename() == "after_depth.png") depth_pngs.push_back(e.path());
  ASSERT_EQ(depth_pngs.size(), 8u);
  for (const fs::path& png : depth_pngs) {
    cv::Mat mm;
    perception::ReadPngFile(png).convertTo(mm, CV_16UC1, 0.1);  // 0.1 mm counts -> mm, exact here
    perception::WritePngFile(png, mm);
    fs::path unit = png;
    ASSERT_TRUE(fs::remove(unit.replace_extension(".json")));
  }
  const geometry::Workspace ws;
  const auto seqs = AllSequences(ws);
  const DatasetReader reader(dir);
  for (const auto& [s, k] : reader.Steps()) {
    SCOPED_TRACE(fmt::format("sequence {} step {}", s, k));
    EXPECT_FALSE(fs::exists(dir / fmt::format("seq_{:06d}", s) / fmt::format("step_{:02d}", k) / "before_depth.json"));
    StepSample got;
    ASSERT_NO_THROW(got = reader.ReadStep(s, k));
    EXPECT_LE(cv::norm(seqs[s][k].step.before.height, got.record.step.before.height, cv::NORM_INF), kHeightTolerance);
    EXPECT_LE(cv::norm(seqs[s][k].step.after.height, got.record.step.after.height, cv::NORM_INF), kHeightTolerance);
  }
  EXPECT_TRUE(CheckDataset(dir).valid());
}

TEST(Dataset, CorruptFilesAreReportedByNameOnReadAndByCheck) {
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  WriteDataset(dir);
  // A truncated PNG, a step.json without a field, a hole mask edited by one cell.
  const fs::path png = dir / "seq_000000" / "step_01" / "after_depth.png";
  WriteBytes(png, FileBytes(png).substr(0, 40));
  const fs::path step_json = dir / "seq_000001" / "step_00" / "step.json";
  Json j = ReadJsonFile(step_json);
  j["action"].erase("q_rc");
  WriteJsonFile(step_json, j);
  const fs::path mask = dir / "seq_000001" / "step_01" / "hole_mask.png";
  cv::Mat m = perception::ReadPngFile(mask);
  m.at<uint8_t>(0, 0) = 255;
  perception::WritePngFile(mask, m);

  const DatasetReader reader(dir);
  EXPECT_TRUE(Contains(MessageOf([&] { reader.ReadStep(0, 1); }), png.string() + ": cannot decode image"));
  EXPECT_TRUE(Contains(MessageOf([&] { reader.ReadStep(1, 0); }), step_json.string() + ": action.q_rc: missing"));
  EXPECT_TRUE(Contains(MessageOf([&] { reader.ReadStep(1, 1); }), mask.string() + ": differs in 1 cells from the mask recomputed"));
  EXPECT_NO_THROW(reader.ReadStep(0, 0));
  EXPECT_TRUE(Contains(MessageOf([&] { reader.ReadStep(3, 0); }), (dir / "seq_000003" / "step_00" / "step.json").string() + ": cannot open file"));

  DatasetCheck report;
  ASSERT_NO_THROW(report = CheckDataset(dir));
  EXPECT_FALSE(report.valid());
  EXPECT_EQ(report.steps, 1) << "only the intact step counts";
  const std::vector<std::string>& problems = report.problems;
  auto listed = [&](const std::string& part) {
    return std::any_of(problems.begin(), problems.end(), [&](const std::string& p) { return p.find(part) != std::string::npos; });
  };
  EXPECT_TRUE(listed(png.string() + ": cannot decode image")) << report.ToJson().dump(2);
  EXPECT_TRUE(listed(step_json.string() + ": action.q_rc: missing")) << report.ToJson().dump(2);
  EXPECT_TRUE(listed(mask.string() + ": differs in 1 cells")) << report.ToJson().dump(2);
}

TEST(Dataset, GarbageManifestIsReportedByNameOnOpenAndByCheck) {
  TempDir tmp("dataset");
  const fs::path dir = tmp.path() / "ds";
  WriteDataset(dir);
  const fs::path manifest = dir / "manifest.json";
  WriteBytes(manifest, "\x89garbage{");
  EXPECT_TRUE(Contains(MessageOf([&] { DatasetReader r(dir); }), manifest.string() + ": not valid JSON"));
  DatasetCheck report;
  ASSERT_NO_THROW(report = CheckDataset(dir));
  ASSERT_EQ(report.problems.size(), 1u);
  EXPECT_TRUE(Contains(report.problems[0], manifest.string() + ": not valid JSON"));

  // A well-formed manifest with a wrong field names the field.
  WriteJsonFile(manifest, {{"format", "form2fit-dataset"}, {"version", 99}});
  EXPECT_EQ(MessageOf([&] { DatasetReader r(dir); }), manifest.string() + ": version: this reader knows versions 1 to 2, got 99");
}

}  // namespace
}  // namespace form2fit::data
