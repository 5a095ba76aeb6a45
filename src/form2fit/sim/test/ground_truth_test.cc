#include "form2fit/sim/ground_truth.h"

#include <gtest/gtest.h>

#include "form2fit/sim/test/test_scenes.h"

namespace form2fit::sim {
namespace {

TEST(ObjectLabelMap, LooseBlockCoversItsFootprintCells) {
  World world(testing::BlockScene(false, 0.3));
  world.Settle();
  const geometry::Workspace ws;
  const cv::Mat labels = ObjectLabelMap(world, ws);
  ASSERT_EQ(labels.rows, ws.rows());
  ASSERT_EQ(labels.cols, ws.cols());
  const geometry::RigidTransform X = world.ObjectPose(0);
  const geometry::PolygonSet footprint =
      geometry::Transformed(world.object_type(0).footprint, geometry::Pose2{X.translation().x(), X.translation().y(), geometry::YawOf(X)});
  int labelled = 0, inside = 0;
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c) {
      const bool in = geometry::Contains(footprint, ws.CellCenter(r, c));
      inside += in;
      if (labels.at<int32_t>(r, c) == 0) {
        ++labelled;
        EXPECT_TRUE(in || geometry::DistanceToBoundary(footprint.front(), ws.CellCenter(r, c)) < 1e-4) << r << ", " << c;
      } else {
        EXPECT_EQ(labels.at<int32_t>(r, c), -1);
      }
    }
  // Every cell whose centre is on the block is labelled (the block's top covers it).
  EXPECT_EQ(labelled, inside);
  EXPECT_NEAR(inside, 0.06 * 0.03 / (ws.pixel_size() * ws.pixel_size()), 40);  // 450 cells, +- the rim
}

TEST(ObjectLabelMap, SeatedBlockIsLabelledInsideTheKit) {
  World world(testing::BlockScene(true));
  world.Settle();
  const geometry::Workspace ws;
  const cv::Mat labels = ObjectLabelMap(world, ws);
  const Eigen::Vector2d rc = ws.CellOf(geometry::Point2(-0.2, 0));
  EXPECT_EQ(labels.at<int32_t>(int(rc.x()), int(rc.y())), 0);
  const Eigen::Vector2d rim = ws.CellOf(geometry::Point2(-0.2 + 0.045, 0));
  EXPECT_EQ(labels.at<int32_t>(int(rim.x()), int(rim.y())), -1);
}

TEST(HeightmapLabelMap, LabelsExactlyTheCellsTheHeightmapRaises) {
  World world(testing::BlockScene(false, 0.3));
  world.Settle();
  const geometry::Workspace ws;
  SimCamera camera(world);
  const cv::Mat labels = HeightmapLabelMap(camera, ws);
  const perception::Heightmap hm = perception::ComputeHeightmap(camera.Capture(), ws);
  const cv::Mat centre = ObjectLabelMap(world, ws);
  ASSERT_EQ(labels.rows, ws.rows());
  ASSERT_EQ(labels.cols, ws.cols());
  int labelled = 0, centre_labelled = 0, disagree = 0;
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c) {
      const int label = labels.at<int32_t>(r, c);
      ASSERT_TRUE(label == 0 || label == -1) << r << ", " << c;
      // The object half (x > 0) holds the block alone on the table (at 0).
      const bool raised = hm.height.at<float>(r, c) > 1e-4f;
      if (c >= ws.half_cols()) disagree += raised != (label == 0);
      labelled += label == 0;
      if (centre.at<int32_t>(r, c) == 0) {
        ++centre_labelled;
        EXPECT_EQ(label, 0) << "a cell whose centre is on the block shows the block: " << r << ", " << c;
      }
    }
  EXPECT_EQ(disagree, 0);
  // The highest-point rule also takes the cells the block covers only partly: about one ring of
  // rim cells more than the centre-sampled map (a 60 x 30 mm block: 2 * (30 + 15) cells at 2 mm).
  EXPECT_GT(labelled, centre_labelled);
  EXPECT_LT(labelled, centre_labelled + 2 * (30 + 15) + 8);
}

}  // namespace
}  // namespace form2fit::sim
