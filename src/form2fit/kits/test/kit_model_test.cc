#include "form2fit/kits/kit_model.h"

#include <fstream>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit::kits {
namespace {

const std::filesystem::path kTestKits = std::filesystem::path(FORM2FIT_SOURCE_DIR) / "testdata" / "kits";

/// Parses `text` as a kit file named "bad.json" and returns the error message ("" if it parsed).
std::string ErrorOf(const std::string& text) {
  try {
    ParseKit(Json::parse(text), "bad.json", kTestKits);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const char* kGoodKit = R"({
  "name": "k", "plate": {"size_mm": [100, 70], "thickness_mm": 20},
  "objects": {"block": {"outline_mm": [[-30, -15], [30, -15], [30, 15], [-30, 15]], "height_mm": 25}},
  "slots": [{"object": "block", "pose": [0, 0, 0], "depth_mm": 12}]})";

TEST(KitModel, ParsesUnitsIntoMetresAndRadians) {
  const KitModel kit = ParseKit(Json::parse(kGoodKit), "good.json", kTestKits);
  EXPECT_DOUBLE_EQ(kit.plate_width, 0.1);
  EXPECT_DOUBLE_EQ(kit.thickness, 0.02);
  ASSERT_EQ(kit.slots.size(), 1u);
  EXPECT_NEAR(kit.slots[0].seat_z, 0.008, 1e-12);
  EXPECT_NEAR(kit.objects[0].height, 0.025, 1e-12);
  EXPECT_EQ(kit.objects[0].outline_symmetry, 2);  // a rectangle
}

TEST(KitModel, OutlineIsRecentredOnItsCentroid) {
  Json j = Json::parse(kGoodKit);
  j["objects"]["block"]["outline_mm"] = {{0, 0}, {60, 0}, {60, 30}, {0, 30}};
  const KitModel kit = ParseKit(j, "shifted.json", kTestKits);
  const auto c = geometry::Centroid(kit.objects[0].footprint);
  EXPECT_NEAR(c.norm(), 0, 1e-9);
}

TEST(KitModel, BadFilesNameFileAndField) {
  Json j = Json::parse(kGoodKit);
  j["objects"]["block"]["height_mm"] = -1;
  EXPECT_EQ(ErrorOf(j.dump()), "bad.json: objects.block.height_mm: must be > 0, got -1");

  j = Json::parse(kGoodKit);
  j["slots"][0]["object"] = "nope";
  EXPECT_EQ(ErrorOf(j.dump()), "bad.json: slots[0].object: unknown object 'nope'");

  j = Json::parse(kGoodKit);
  j["plate"].erase("thickness_mm");
  EXPECT_EQ(ErrorOf(j.dump()), "bad.json: plate.thickness_mm: missing");

  j = Json::parse(kGoodKit);
  j["slots"][0]["depth_mm"] = 25;
  EXPECT_NE(ErrorOf(j.dump()).find("bad.json: slots[0].depth_mm: must be in (0, plate thickness"), std::string::npos);

  j = Json::parse(kGoodKit);
  j["objects"]["block"]["outline_mm"] = {{0, 0}, {10, 10}, {10, 0}, {0, 10}};  // a bow tie
  EXPECT_EQ(ErrorOf(j.dump()), "bad.json: objects.block.outline_mm: outline crosses itself");

  j = Json::parse(kGoodKit);
  j["objects"]["block"]["gray"] = "light";
  EXPECT_EQ(ErrorOf(j.dump()), "bad.json: objects.block.gray: must be a number, got \"light\"");
}

TEST(KitModel, ObjectThatDoesNotFitThePlateIsAnError) {
  Json j = Json::parse(kGoodKit);
  j["plate"]["size_mm"] = {60, 40};
  const std::string e = ErrorOf(j.dump());
  EXPECT_NE(e.find("bad.json: slots[0]: cavity for 'block'"), std::string::npos) << e;
  EXPECT_NE(e.find("crosses the plate edge"), std::string::npos) << e;
}

TEST(KitModel, OverlappingCavitiesOfOneLayerAreAnError) {
  Json j = Json::parse(kGoodKit);
  j["plate"]["size_mm"] = {200, 70};
  j["slots"].push_back({{"object", "block"}, {"pose", {40, 0, 0}}, {"depth_mm", 12}});
  const std::string e = ErrorOf(j.dump());
  EXPECT_NE(e.find("bad.json: slots[1]: cavity overlaps slots[0]"), std::string::npos) << e;
}

TEST(KitModel, KitLargerThanTheKitHalfIsAnError) {
  Json j = Json::parse(kGoodKit);
  j["plate"]["size_mm"] = {400, 400};
  const std::string e = ErrorOf(j.dump());
  EXPECT_NE(e.find("bad.json: plate.size_mm: plate diagonal 566 mm does not fit"), std::string::npos) << e;
}

TEST(KitModel, UpperLayerSeatsOnTheObjectsBelow) {
  Json j = Json::parse(kGoodKit);
  j["plate"]["size_mm"] = {120, 80};
  j["plate"]["thickness_mm"] = 50;
  j["slots"] = {{{"object", "block"}, {"pose", {0, 0, 0}}, {"depth_mm", 45}, {"layer", 0}},
                {{"object", "block"}, {"pose", {0, 0, 0}}, {"depth_mm", 15}, {"layer", 1}}};
  const KitModel kit = ParseKit(j, "layers.json", kTestKits);
  EXPECT_NEAR(kit.slots[1].seat_z, 0.005 + 0.025, 1e-12);  // floor at 5 mm + a 25 mm block
}

TEST(KitModel, UpperLayerWithoutSupportIsAnError) {
  Json j = Json::parse(kGoodKit);
  j["slots"][0]["layer"] = 1;
  EXPECT_NE(ErrorOf(j.dump()).find("bad.json: slots[0].layer: layer 1 slot has no layer 0 slot under it"), std::string::npos);
}

TEST(KitModel, MissingFileAndUnknownKitAreReported) {
  try {
    LoadKit("/nonexistent/kit.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/kit.json: cannot open file");
  }
  try {
    ResolveKit("no-such-kit");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown kit 'no-such-kit'"), std::string::npos);
  }
}

TEST(KitModel, MalformedJsonNamesTheFile) {
  const auto path = std::filesystem::temp_directory_path() / "form2fit_malformed_kit.json";
  std::ofstream(path) << "{\"name\": \"x\", ";
  try {
    LoadKit(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path.string() + ": not valid JSON", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace form2fit::kits

namespace form2fit::kits {
namespace {

TEST(KitModel, HoleOutsideTheOutlineIsAnError) {
  Json j = Json::parse(kGoodKit);
  j["objects"]["block"]["holes_mm"] = {{{40, 0}, {45, 0}, {45, 5}, {40, 5}}};
  EXPECT_EQ(ErrorOf(j.dump()), "bad.json: objects.block.holes_mm: holes must lie inside the outline and not overlap");
  j["objects"]["block"]["holes_mm"] = {{{-5, -5}, {5, -5}, {5, 5}, {-5, 5}}};
  const KitModel kit = ParseKit(j, "holed.json", kTestKits);
  EXPECT_NEAR(geometry::Area(kit.objects[0].footprint), 60e-3 * 30e-3 - 10e-3 * 10e-3, 1e-9);
}

}  // namespace
}  // namespace form2fit::kits

namespace form2fit::kits {
namespace {

// Numbers no kit has (the fuzzer's 1e300) are refused by field before Clipper
// sees them: Clipper throws its own exception outside its range (fuzz/regressions/kit, mesh).
TEST(KitModel, NumbersBeyondAHundredMetresAreRefusedByField) {
  Json j = Json::parse(kGoodKit);
  j["objects"]["block"]["outline_mm"][1][0] = 1e300;
  EXPECT_NE(ErrorOf(j.dump()).find("bad.json: objects.block.outline_mm[1][0]: must be in [-100000, 100000]"), std::string::npos) << ErrorOf(j.dump());
  j = Json::parse(kGoodKit);
  j["slots"][0]["pose"][0] = 2e5;
  EXPECT_NE(ErrorOf(j.dump()).find("bad.json: slots[0].pose[0]: must be in [-100000, 100000]"), std::string::npos) << ErrorOf(j.dump());
  j = Json::parse(kGoodKit);
  j["plate"]["size_mm"][1] = 1e12;
  EXPECT_NE(ErrorOf(j.dump()).find("bad.json: plate.size_mm[1]: must be in [-100000, 100000]"), std::string::npos) << ErrorOf(j.dump());
}

TEST(KitModel, AMeshVertexBeyondTheGeometrysRangeIsRefusedNamingTheFile) {
  const auto path = std::filesystem::temp_directory_path() / "form2fit_far_vertex.obj";
  std::ofstream(path) << "v 0 0 0\nv 10 0 0\nv 0 1e9 5\nf 1 2 3\n";  // millimetres: 1000 km
  try {
    ImportMesh(path, MeshImport{});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ": vertex 2 is at (0, 1e+06, 0.005) m"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace form2fit::kits

namespace form2fit::kits {
namespace {

// The fuzzer's meshes (fuzz/regressions/mesh; the first byte picks the extension as mesh_fuzz does):
// refused with an InputError naming the file, never an invariant failure or Clipper's own error;
// the one whose footprint broke the convex decomposition's merge loads.
// A mesh input of fuzz/regressions/mesh written as the file mesh_fuzz reads: the first byte picks
// the extension, the rest is the file.
std::filesystem::path WriteFuzzMesh(const std::string& name) {
  std::ifstream in(std::filesystem::path(FORM2FIT_SOURCE_DIR) / "fuzz" / "regressions" / "mesh" / name, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_GT(bytes.size(), 1u) << name;
  static const char* kExtensions[] = {".obj", ".stl", ".OBJ", ".STL"};
  const auto path = std::filesystem::temp_directory_path() /
                    ("form2fit_fuzz_" + name + kExtensions[bytes.empty() ? 0 : static_cast<unsigned char>(bytes[0]) % 4]);
  std::ofstream(path, std::ios::binary) << (bytes.empty() ? bytes : bytes.substr(1));
  return path;
}

TEST(KitModel, TheFuzzersDegenerateMeshesLoadOrAreInputErrorsNamingTheFile) {
  const auto loads = WriteFuzzMesh("convex_decomposition_diagonal");
  EXPECT_FALSE(ObjectFromMesh("fuzz", loads, MeshImport{}, 0.8, -1).pieces.empty());
  std::filesystem::remove(loads);
  for (const std::string name : {"clipper_range", "clipper_execute_fails"}) {
    const auto path = WriteFuzzMesh(name);
    try {
      ObjectFromMesh("fuzz", path, MeshImport{}, 0.8, -1);
      FAIL() << name << ": loaded";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(path.string() + ": ", 0), 0u) << name << ": " << e.what();
    }
    std::filesystem::remove(path);
  }
}

}  // namespace
}  // namespace form2fit::kits
