#include "form2fit/data/time_reversal.h"

#include <gtest/gtest.h>

#include "form2fit/data/test/test_heightmaps.h"

#include "form2fit/common/error.h"

namespace form2fit::data {
namespace {

using testing::Clone;
using testing::Empty;
using testing::Fill;
using testing::kFloor;
using testing::kObject;
using testing::kPlate;

using perception::Heightmap;


// A kit plate at rows 80-160, cols 30-130 with two cavities (floors at 10 mm) holding object A
// (12 x 8 cells) and object B (6 x 6 cells), both 20 mm tall.
Heightmap FullKit(const geometry::Workspace& ws) {
  Heightmap hm = Empty(ws);
  Fill(hm, 80, 160, 30, 130, kPlate);
  Fill(hm, 98, 114, 48, 60, kFloor);    // cavity A
  Fill(hm, 100, 112, 50, 58, kFloor + kObject);  // A
  Fill(hm, 128, 138, 88, 98, kFloor);   // cavity B
  Fill(hm, 130, 136, 90, 96, kFloor + kObject);  // B
  return hm;
}

TEST(TimeReversal, HandMadeTwoStepSequenceGivesTheExactLabels) {
  const geometry::Workspace ws;
  const int half = ws.half_cols();
  // Step 1: A picked at its centre (106, 54), turned 90 degrees, placed at (200, 300).
  DisassemblyStep s1;
  s1.before = FullKit(ws);
  s1.after = FullKit(ws);
  Fill(s1.after, 100, 112, 50, 58, kFloor);  // A's cavity is empty
  // Turned 90 degrees counter-clockwise in (x, y) = (col, row): (dc, dr) -> (-dr, dc), so the
  // 12-row x 8-col block becomes 8 rows x 12 cols around q.
  Fill(s1.after, 196, 204, 294, 306, kObject);
  s1.p_rc = {106, 54};
  s1.q_rc = {200, 300};
  s1.theta = M_PI / 2;
  s1.failed_rc = {{150, 20}};
  const StepLabels l1 = TimeReversalLabels(s1, ws);

  ASSERT_EQ(l1.suction_kit.size(), 2u);
  EXPECT_EQ(l1.suction_kit[0].rc, Eigen::Vector2d(106, 54));
  EXPECT_TRUE(l1.suction_kit[0].positive);
  EXPECT_EQ(l1.suction_kit[1].rc, Eigen::Vector2d(150, 20));
  EXPECT_FALSE(l1.suction_kit[1].positive);
  EXPECT_EQ(l1.suction_object.rc, Eigen::Vector2d(200, 300 - half));
  EXPECT_EQ(l1.place.rc, Eigen::Vector2d(106, 54));

  ASSERT_EQ(l1.hole_mask.cols, half);
  ASSERT_EQ(l1.object_mask.cols, ws.cols() - half);
  cv::Mat expected_hole = cv::Mat::zeros(ws.rows(), half, CV_8UC1);
  expected_hole(cv::Range(100, 112), cv::Range(50, 58)).setTo(255);
  cv::Mat expected_object = cv::Mat::zeros(ws.rows(), ws.cols() - half, CV_8UC1);
  expected_object(cv::Range(196, 204), cv::Range(294 - half, 306 - half)).setTo(255);
  EXPECT_EQ(cv::countNonZero(l1.hole_mask != expected_hole), 0);
  EXPECT_EQ(cv::countNonZero(l1.object_mask != expected_object), 0);

  // One correspondence per interior hole cell (the 12 x 8 block less its rim: 10 x 6), each
  // landing on the placed object, and the map is the rotation: the interior corner cell (101, 51)
  // (centre 101.5, 51.5) goes to q + R(90)(-2.5, -4.5).
  ASSERT_EQ(l1.correspondences.size(), 60u);
  for (const auto& c : l1.correspondences)
    EXPECT_TRUE(expected_object.at<uint8_t>(int(std::floor(c.object_rc.x())), int(std::floor(c.object_rc.y())))) << c.hole_rc.transpose();
  const auto corner = std::find_if(l1.correspondences.begin(), l1.correspondences.end(),
                                   [](const Correspondence& c) { return c.hole_rc == Eigen::Vector2i(101, 51); });
  ASSERT_NE(corner, l1.correspondences.end());
  // (dc, dr) = (51.5 - 54, 101.5 - 106) = (-2.5, -4.5) -> (4.5, -2.5): col 304.5, row 197.5.
  EXPECT_NEAR(corner->object_rc.x(), 197.5, 1e-12);
  EXPECT_NEAR(corner->object_rc.y(), 304.5 - half, 1e-12);

  // Step 2: B picked at (133, 93), not turned, placed at (300, 400); step 1's hole and object stay.
  DisassemblyStep s2;
  s2.before = Clone(s1.after);
  s2.after = Clone(s1.after);
  Fill(s2.after, 130, 136, 90, 96, kFloor);
  Fill(s2.after, 297, 303, 397, 403, kObject);
  s2.p_rc = {133, 93};
  s2.q_rc = {300, 400};
  const StepLabels l2 = TimeReversalLabels(s2, ws);
  EXPECT_EQ(cv::countNonZero(l2.hole_mask), 36);
  EXPECT_EQ(cv::countNonZero(l2.hole_mask(cv::Range(130, 136), cv::Range(90, 96))), 36);
  EXPECT_EQ(cv::countNonZero(l2.object_mask(cv::Range(297, 303), cv::Range(397 - half, 403 - half))), 36);
  EXPECT_EQ(cv::countNonZero(l2.object_mask), 36) << "step 1's object did not move and is not in step 2's mask";
  EXPECT_EQ(l2.correspondences.size(), 16u);  // the 6 x 6 block's 4 x 4 interior
  for (const auto& c : l2.correspondences) {
    EXPECT_NEAR(c.object_rc.x(), c.hole_rc.x() + 0.5 + (300 - 133), 1e-12);
    EXPECT_NEAR(c.object_rc.y(), c.hole_rc.y() + 0.5 + (400 - 93) - half, 1e-12);
  }
}

TEST(TimeReversal, MapKitToObjectIsTheSuctionToolsMotion) {
  // Turning by theta about p then moving p to q: p itself lands on q; a point one column right of
  // p (world +x) turned 90 degrees counter-clockwise lands one row down-grid (world +y) of q.
  const Eigen::Vector2d p(10, 20), q(50, 300);
  EXPECT_TRUE(MapKitToObject(p, p, q, 1.234).isApprox(q));
  EXPECT_TRUE(MapKitToObject(Eigen::Vector2d(10, 21), p, q, M_PI / 2).isApprox(Eigen::Vector2d(51, 300)));
}

TEST(TimeReversal, ActionsOutsideTheirHalvesAreRejected) {
  const geometry::Workspace ws;
  DisassemblyStep s;
  s.before = FullKit(ws);
  s.after = FullKit(ws);
  s.p_rc = {100, 300};  // in the object half
  s.q_rc = {200, 300};
  try {
    TimeReversalLabels(s, ws);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "time reversal: pick (100, 300) is not in the kit half");
  }
}

}  // namespace
}  // namespace form2fit::data
