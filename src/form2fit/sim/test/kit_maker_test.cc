#include "form2fit/kits/kit_maker.h"

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/kits/kit_model.h"
#include "form2fit/sim/test/test_scenes.h"

namespace form2fit::sim {
namespace {

const std::filesystem::path kMeshes = std::filesystem::path(FORM2FIT_SOURCE_DIR) / "kits" / "meshes";
/// Debian's assimp-testmodels (installed by scripts/setup.sh): exports from MilkShape 3D, Blender,
/// trueSpace and others, in arbitrary units and Y-up.
const std::filesystem::path kThirdParty = "/usr/share/assimp/models";

double OracleSuccess(const std::filesystem::path& kit_file, int trials) {
  return testing::OracleSuccessRate({kits::LoadKit(kit_file)}, trials, 1);
}

TEST(KitMaker, OurMeshesMakeAKitTheOracleFills) {
  const auto out = std::filesystem::temp_directory_path() / "form2fit_kitmaker_ours.json";
  const Json kit = kits::MakeKit({kMeshes / "bracket.obj", kMeshes / "hexnut.stl"}, out, kits::KitMakerOptions{});
  WriteJsonFile(out, kit);
  const kits::KitModel parsed = kits::LoadKit(out);
  ASSERT_EQ(parsed.objects.size(), 2u);
  EXPECT_EQ(parsed.objects[0].symmetry, 1);  // the L bracket
  EXPECT_EQ(parsed.objects[1].symmetry, 6);  // the hexagonal nut, estimated
  EXPECT_GE(parsed.objects[0].pieces.size(), 2u) << "an L collides as an L, not as its hull";
  EXPECT_DOUBLE_EQ(OracleSuccess(out, 2), 1.0);
}

TEST(KitMaker, ThirdPartyExportsMakeAKitTheOracleFills) {
  ASSERT_TRUE(std::filesystem::exists(kThirdParty / "OBJ" / "spider.obj")) << "run scripts/setup.sh (assimp-testmodels)";
  kits::KitMakerOptions opt;
  opt.scale = Eigen::Vector3d::Ones();
  opt.up = 'y';
  opt.fit_size = 0.07;
  const auto out = std::filesystem::temp_directory_path() / "form2fit_kitmaker_thirdparty.json";
  // Several groups and ~1200 faces (spider), a binary STL from Blender, a quad-faced cube.
  const Json kit = kits::MakeKit({kThirdParty / "OBJ" / "spider.obj", kThirdParty / "STL" / "Wuson.stl", kThirdParty / "OBJ" / "box.obj"}, out, opt);
  WriteJsonFile(out, kit);
  const kits::KitModel parsed = kits::LoadKit(out);
  ASSERT_EQ(parsed.slots.size(), 3u);
  for (const auto& o : parsed.objects) {
    const auto box = geometry::BoundingBox(o.footprint);
    EXPECT_NEAR(std::max(box.width(), box.height()), 0.07, 1e-3) << o.name << ": --size-mm fits the longer side";
  }
  // The cube and the duck seat; the spider stands on splayed legs that catch the drafted walls and
  // tilts about 10 degrees, so it is not always judged seated: kits make cuts cavities from
  // footprints and assumes parts that rest flat (the paper's face-down assumption).
  EXPECT_GE(OracleSuccess(out, 3), 0.6);
}

TEST(KitMaker, PartsTooLargeForTheKitHalfAreAnError) {
  kits::KitMakerOptions opt;
  opt.scale = Eigen::Vector3d::Ones();  // the bracket's millimetres read as metres
  try {
    kits::MakeKit({kMeshes / "bracket.obj"}, "/tmp/huge.json", opt);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("does not fit"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--size-mm"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace form2fit::sim
