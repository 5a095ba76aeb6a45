#pragma once
// A hand-made disassembly dataset for the nn tests: a small workspace (64 x 128 cells at 2 mm), a
// plate with one L-shaped cavity holding an L-shaped object, picked at a fixed point and placed in
// the object half at a seeded position and turn, drawn exactly by the time-reversal map.

#include <cmath>
#include <filesystem>

#include <Eigen/Core>

#include "form2fit/common/random.h"
#include "form2fit/data/dataset_writer.h"
#include "form2fit/data/test/test_heightmaps.h"
#include "form2fit/data/time_reversal.h"
#include "form2fit/geometry/workspace.h"

namespace form2fit::nn::testing {

inline geometry::WorkspaceConfig SmallWorkspace() {
  geometry::WorkspaceConfig c;
  c.rows = 64;
  c.cols = 128;
  return c;
}

/// The L in kit-half cells: a 12 x 6 bar and a 6 x 10 foot.
inline bool InL(double r, double c) { return (r >= 26 && r < 38 && c >= 24 && c < 30) || (r >= 32 && r < 38 && c >= 30 && c < 40); }
inline const Eigen::Vector2d kPick(31.5, 27.5);

/// Writes `sequences` one-step sequences (ids 0..n-1: id % 10 == 8 valid, 9 test), with
/// `camera` as the manifest's camera (collect writes intrinsics, X_WC and sensor; {}: none).
inline void WriteSyntheticDataset(const std::filesystem::path& dir, int sequences, uint64_t seed = 3, const Json& camera = Json::object()) {
  using data::testing::Fill;
  const geometry::Workspace ws(SmallWorkspace());
  data::DatasetInfo info;
  info.kit = "synthetic-l";
  info.kit_file = "synthetic";
  info.seed = seed;
  info.sequences = sequences;
  info.workspace = SmallWorkspace();
  info.camera = camera;
  info.kit_pose = Json::object();
  data::DatasetWriter writer(dir, info, false);
  for (int s = 0; s < sequences; ++s) {
    Rng rng = MakeRng(seed, s);
    data::StepRecord rec;
    perception::Heightmap before = data::testing::Empty(ws);
    Fill(before, 12, 52, 12, 52, data::testing::kPlate, 90);
    for (int r = 25; r < 39; ++r)  // the cavity: the L grown by one cell, floor at 10 mm
      for (int c = 23; c < 41; ++c)
        if (InL(r, c) || InL(r - 1, c) || InL(r + 1, c) || InL(r, c - 1) || InL(r, c + 1)) Fill(before, r, r + 1, c, c + 1, data::testing::kFloor, 60);
    perception::Heightmap after = data::testing::Clone(before);
    for (int r = 0; r < 64; ++r)
      for (int c = 0; c < 64; ++c)
        if (InL(r + 0.5, c + 0.5)) Fill(before, r, r + 1, c, c + 1, data::testing::kFloor + data::testing::kObject, c < 28 ? 220 : 160);
    const double theta = Uniform(rng, -M_PI, M_PI);
    const Eigen::Vector2d q(Uniform(rng, 20, 44), 64 + Uniform(rng, 20, 44));
    for (int r = 0; r < 64; ++r)
      for (int c = 64; c < 128; ++c) {
        // The kit point that lands on this cell: p + R(-theta) (cell - q), in (x = col, y = row).
        const double dx = c + 0.5 - q.y(), dy = r + 0.5 - q.x();
        const double kx = kPick.y() + std::cos(theta) * dx + std::sin(theta) * dy;
        const double ky = kPick.x() - std::sin(theta) * dx + std::cos(theta) * dy;
        if (InL(ky, kx)) Fill(after, r, r + 1, c, c + 1, data::testing::kObject, kx < 28 ? 220 : 160);
      }
    rec.step.before = before;
    rec.step.after = after;
    rec.step.p_rc = kPick;
    rec.step.q_rc = q;
    rec.step.theta = theta;
    rec.step.failed_rc = {{15, 15}};
    const geometry::Point2 p_W = ws.CellCenter(kPick.x() - 0.5, kPick.y() - 0.5), q_W = ws.CellCenter(q.x() - 0.5, q.y() - 0.5);
    rec.p_W = {p_W.x(), p_W.y(), 0.03};
    rec.q_W = {q_W.x(), q_W.y(), 0.02};
    writer.WriteStep(s, 0, rec);
    writer.FinishSequence(s, 1, 2, 1, data::RewindRecord{1, true, 0});
  }
}

}  // namespace form2fit::nn::testing
