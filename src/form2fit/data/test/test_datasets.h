#pragma once
// A small hand-made dataset for the data tests: two sequences of two steps each on the kit of
// time_reversal_test.cc, written by DatasetWriter; and file helpers.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "form2fit/data/dataset.h"
#include "form2fit/data/dataset_writer.h"
#include "form2fit/data/test/test_heightmaps.h"
#include "form2fit/perception/test/test_util.h"

namespace form2fit::data::testing {

namespace fs = std::filesystem;
using perception::Heightmap;

/// Heights are whole millimetres in these hand-made maps, so the PNG's 0.1 mm counts hold them
/// exactly; a float read back differs from the float written by at most rounding of the scale.
inline constexpr double kHeightTolerance = 1e-6;  // metres; far below the 0.1 mm quantum
/// Heights that are not whole counts read back within half a count (0.05 mm), plus float32 rounding.
inline constexpr double kHalfCountTolerance = 0.00005 + 1e-7;
inline constexpr double kMmRoundTrip = 1e-12;     // metres; p_W and q_W pass through "* 1000, / 1000"
inline constexpr uint8_t kPlateGray = 90, kObjectGray = 200;

inline void Label(cv::Mat& labels, int r0, int r1, int c0, int c1, int object) { labels(cv::Range(r0, r1), cv::Range(c0, c1)).setTo(object); }

// The kit of time_reversal_test.cc: a plate at rows 80-160, cols 30-130 with cavity A holding
// object 0 (12 x 8 cells) and cavity B holding object 1 (6 x 6 cells), both 20 mm tall.
inline Heightmap FullKit(const geometry::Workspace& ws) {
  Heightmap hm = Empty(ws);
  Fill(hm, 80, 160, 30, 130, kPlate, kPlateGray);
  Fill(hm, 98, 114, 48, 60, kFloor, kPlateGray);
  Fill(hm, 100, 112, 50, 58, kFloor + kObject, kObjectGray);
  Fill(hm, 128, 138, 88, 98, kFloor, kPlateGray);
  Fill(hm, 130, 136, 90, 96, kFloor + kObject, kObjectGray);
  return hm;
}

inline cv::Mat NoLabels(const geometry::Workspace& ws) { return cv::Mat(ws.rows(), ws.cols(), CV_32SC1, cv::Scalar(-1)); }

/// Two steps: object 0 picked at its centre, turned 90 degrees and placed at (qa_row, qa_col);
/// then object 1 picked, not turned, placed at (300, 400). Truth is exactly the objects.
inline std::vector<StepRecord> Sequence(const geometry::Workspace& ws, int qa_row, int qa_col) {
  std::vector<StepRecord> steps(2);
  cv::Mat truth0 = NoLabels(ws);
  Label(truth0, 100, 112, 50, 58, 0);
  Label(truth0, 130, 136, 90, 96, 1);
  StepRecord& a = steps[0];
  a.step.before = FullKit(ws);
  a.step.after = FullKit(ws);
  Fill(a.step.after, 100, 112, 50, 58, kFloor, kPlateGray);
  // Turned 90 degrees: 12 rows x 8 cols become 8 rows x 12 cols around q.
  Fill(a.step.after, qa_row - 4, qa_row + 4, qa_col - 6, qa_col + 6, kObject, kObjectGray);
  a.step.p_rc = {106, 54};
  a.step.q_rc = {qa_row, qa_col};
  a.step.theta = M_PI / 2;
  a.step.failed_rc = {{150, 20}, {90.25, 40.5}};
  a.p_W = {-0.355, -0.147, 0.03};
  a.q_W = {0.15, 0.04, 0.02};
  a.truth.labels_before = truth0.clone();
  a.truth.labels_after = truth0.clone();
  Label(a.truth.labels_after, 100, 112, 50, 58, -1);
  Label(a.truth.labels_after, qa_row - 4, qa_row + 4, qa_col - 6, qa_col + 6, 0);
  a.truth.object = 0;
  a.truth.poses = {{"before", {{"x_mm", -355.0}}}, {"after", {{"x_mm", 150.0}}}};

  StepRecord& b = steps[1];
  b.step.before = Clone(a.step.after);
  b.step.after = Clone(a.step.after);
  Fill(b.step.after, 130, 136, 90, 96, kFloor, kPlateGray);
  Fill(b.step.after, 297, 303, 397, 403, kObject, kObjectGray);
  b.step.p_rc = {133, 93};
  b.step.q_rc = {300, 400};
  b.step.theta = 0;
  b.p_W = {-0.27, -0.093, 0.03};
  b.q_W = {0.337, 0.24, 0.02};
  b.truth.labels_before = a.truth.labels_after.clone();
  b.truth.labels_after = a.truth.labels_after.clone();
  Label(b.truth.labels_after, 130, 136, 90, 96, -1);
  Label(b.truth.labels_after, 297, 303, 397, 403, 1);
  b.truth.object = 1;
  b.truth.poses = {{"note", "second"}};
  return steps;
}

inline DatasetInfo Info() {
  DatasetInfo info;
  info.kit = "test_kit";
  info.kit_file = "kits/test_kit.json";
  info.seed = 7;
  info.sequences = 2;
  info.camera = {{"fx", 800.0}, {"height_mm", 1000.0}};
  info.kit_pose = {{"x_mm", -200.0}, {"yaw_deg", 15.0}};
  return info;
}

inline std::vector<std::vector<StepRecord>> AllSequences(const geometry::Workspace& ws) { return {Sequence(ws, 200, 300), Sequence(ws, 150, 330)}; }

inline void Finish(DatasetWriter& writer, int id) {
  writer.FinishSequence(id, 2, 3 + id, 2, RewindRecord{2, id == 0, id == 0 ? 0 : 1}, {{"seed", 1000 + id}, {"note", "x"}});
}

inline void WriteDataset(const fs::path& dir) {
  const geometry::Workspace ws;
  const auto seqs = AllSequences(ws);
  DatasetWriter writer(dir, Info(), false);
  for (int s = 0; s < 2; ++s) {
    for (int k = 0; k < 2; ++k) writer.WriteStep(s, k, seqs[s][k]);
    Finish(writer, s);
  }
}

inline std::string FileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

inline void WriteBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

/// Every file under `dir`, relative path -> bytes.
inline std::map<std::string, std::string> Tree(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).string()] = FileBytes(e.path());
  return out;
}

inline void ExpectSameLabels(const StepLabels& a, const StepLabels& b) {
  ASSERT_EQ(a.suction_kit.size(), b.suction_kit.size());
  for (size_t i = 0; i < a.suction_kit.size(); ++i) {
    EXPECT_EQ(a.suction_kit[i].rc, b.suction_kit[i].rc);
    EXPECT_EQ(a.suction_kit[i].positive, b.suction_kit[i].positive);
  }
  EXPECT_EQ(a.suction_object.rc, b.suction_object.rc);
  EXPECT_EQ(a.place.rc, b.place.rc);
  EXPECT_EQ(a.theta, b.theta);
  EXPECT_EQ(cv::countNonZero(a.hole_mask != b.hole_mask), 0);
  EXPECT_EQ(cv::countNonZero(a.object_mask != b.object_mask), 0);
  ASSERT_EQ(a.correspondences.size(), b.correspondences.size());
  for (size_t i = 0; i < a.correspondences.size(); ++i) {
    EXPECT_EQ(a.correspondences[i].hole_rc, b.correspondences[i].hole_rc);
    EXPECT_TRUE(a.correspondences[i].object_rc.isApprox(b.correspondences[i].object_rc, 1e-12));
  }
}

}  // namespace form2fit::data::testing
