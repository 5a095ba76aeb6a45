#include "form2fit/geometry/workspace.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit::geometry {
namespace {

constexpr double kGridTol = 1e-12;

TEST(Workspace, CellOfInvertsCellCenter) {
  const Workspace ws;
  for (const auto& [row, col] : {std::pair{0, 0}, std::pair{17, 300}, std::pair{359, 463}}) {
    const Eigen::Vector2d rc = ws.CellOf(ws.CellCenter(row, col));
    EXPECT_NEAR(rc.x(), row + 0.5, 1e-9);  // the centre is half a cell into the cell
    EXPECT_NEAR(rc.y(), col + 0.5, 1e-9);
    EXPECT_EQ(static_cast<int>(std::floor(rc.x())), row);
    EXPECT_EQ(static_cast<int>(std::floor(rc.y())), col);
  }
}

TEST(Workspace, KitHalfIsNegativeXAndIsTheFirstHalfOfColumns) {
  const Workspace ws;
  EXPECT_EQ(ws.kit_half().x_max, 0.0);
  EXPECT_LT(ws.kit_half().x_min, 0.0);
  EXPECT_EQ(ws.object_half().x_min, 0.0);
  EXPECT_LT(ws.CellCenter(0, ws.half_cols() - 1).x(), 0.0);
  EXPECT_GT(ws.CellCenter(0, ws.half_cols()).x(), 0.0);
  EXPECT_NEAR(ws.bounds().width(), ws.cols() * ws.pixel_size(), kGridTol);
}

TEST(Workspace, OddColumnCountIsRejectedWithTheValue) {
  WorkspaceConfig config;
  config.cols = 463;
  try {
    Workspace ws(config);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cols"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("463"), std::string::npos) << e.what();
  }
}

// Another cell edge covers the same table: 3 mm cells give 240 x 304 (each half 464 / 3 = 154.7
// cells, to a multiple of 8), 1 mm cells 720 x 928; the extent stays within 4 cells a side.
TEST(Workspace, AnotherPixelSizeCoversTheSameTable) {
  const Workspace base;
  for (const auto& [pixel, rows, cols] : {std::tuple{0.003, 240, 304}, std::tuple{0.001, 720, 928}, std::tuple{0.002, 360, 464}}) {
    const Workspace ws(WorkspaceAtPixelSize(pixel));
    EXPECT_EQ(ws.rows(), rows);
    EXPECT_EQ(ws.cols(), cols);
    EXPECT_EQ(ws.rows() % kGridCellMultiple, 0);
    EXPECT_EQ(ws.half_cols() % kGridCellMultiple, 0);
    EXPECT_NEAR(ws.bounds().width(), base.bounds().width(), 2 * kGridCellMultiple / 2 * pixel);
    EXPECT_NEAR(ws.bounds().height(), base.bounds().height(), kGridCellMultiple / 2 * pixel);
  }
  EXPECT_THROW(WorkspaceAtPixelSize(0.02), InputError);
  EXPECT_THROW(WorkspaceAtPixelSize(0), InputError);
}

TEST(Workspace, JsonRoundTripsAndABadFieldIsNamed) {
  const WorkspaceConfig c = WorkspaceAtPixelSize(0.003);
  const Json j = ToJson(c);
  EXPECT_EQ(j.at("half_cols").get<int>(), c.cols / 2);
  const WorkspaceConfig back = WorkspaceConfigFromJson(JsonField(j, "m/model.json", "workspace"));
  EXPECT_TRUE(SameGrid(back, c));
  EXPECT_DOUBLE_EQ(back.max_height, c.max_height);
  EXPECT_FALSE(SameGrid(back, WorkspaceConfig{}));
  EXPECT_EQ(DescribeGrid(c), "240 x 304 cells of 3 mm");
  Json bad = j;
  bad["cols"] = 311;  // odd
  try {
    WorkspaceConfigFromJson(JsonField(bad, "m/model.json", "workspace"));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m/model.json: workspace"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("311"), std::string::npos) << e.what();
  }
  bad = j;
  bad.erase("pixel_size_mm");
  EXPECT_THROW(WorkspaceConfigFromJson(JsonField(bad, "m/model.json", "workspace")), InputError);
}

}  // namespace
}  // namespace form2fit::geometry
