#include "form2fit/sim/object_alone.h"

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/sim/test/test_scenes.h"

namespace form2fit::sim {
namespace {

// The 60 x 30 x 25 mm block alone in the object half, on the default grid and on 3 mm cells: the
// raised cells have the block's area, lie where it was set down and stand 25 mm high.
TEST(ObjectAlone, TheBlockShowsWhereItWasSetOnEitherGrid) {
  const kits::KitModel kit = kits::LoadKit(testing::TestKit("rect"));
  for (const double pixel : {0.002, 0.003}) {
    SCOPED_TRACE(pixel);
    const geometry::Workspace ws(geometry::WorkspaceAtPixelSize(pixel));
    geometry::RigidTransform X_settled;
    const perception::Heightmap hm = RenderObjectAlone(kit, 0, {0.2, 0.05, 0.4}, ws, {}, &X_settled);
    ASSERT_EQ(hm.rows(), ws.rows());
    ASSERT_EQ(hm.cols(), ws.cols());
    EXPECT_NEAR(X_settled.translation().x(), 0.2, 0.002);
    EXPECT_NEAR(X_settled.translation().y(), 0.05, 0.002);
    const perception::Heightmap half = perception::ObjectHalf(hm, ws);
    double n = 0, sum_x = 0, sum_y = 0, top = 0;
    for (int r = 0; r < half.rows(); ++r)
      for (int c = 0; c < half.cols(); ++c)
        if (const float h = half.height.at<float>(r, c); h > kAloneObjectMinHeight) {
          const geometry::Point2 p = ws.CellCenter(r, c + ws.half_cols());
          n += 1, sum_x += p.x(), sum_y += p.y(), top = std::max(top, static_cast<double>(h));
        }
    EXPECT_NEAR(n * pixel * pixel, 0.060 * 0.030, 0.15 * 0.060 * 0.030);
    EXPECT_NEAR(sum_x / n, 0.2, pixel);
    EXPECT_NEAR(sum_y / n, 0.05, pixel);
    EXPECT_NEAR(top, 0.025, 0.002);
  }
}

TEST(ObjectAlone, ATypeWithoutASlotIsAnError) {
  const kits::KitModel kit = kits::LoadKit(testing::TestKit("rect"));
  EXPECT_THROW(RenderObjectAlone(kit, 3, {0.2, 0, 0}, geometry::Workspace()), InputError);
}

}  // namespace
}  // namespace form2fit::sim
