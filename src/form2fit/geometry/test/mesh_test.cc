#include "form2fit/geometry/mesh.h"

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/convex_decomposition.h"

namespace form2fit::geometry {
namespace {

namespace fs = std::filesystem;

// Clipper rounds to 1e-7 m; footprint areas of ~1 m^2 shapes move by far less than this.
constexpr double kAreaTol = 1e-9;
// Coordinates pass through float32 in STL and tinyobjloader: relative error ~6e-8.
constexpr double kFloatTol = 1e-6;
// Exact double arithmetic on unit-sized values.
constexpr double kExactTol = 1e-12;

fs::path TestData(const std::string& name) { return fs::path(FORM2FIT_SOURCE_DIR) / "kits" / "meshes" / name; }

// A fresh directory per test, removed afterwards.
class TempDir : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / fmt::format("form2fit_{}_{}_{}", info->test_suite_name(), info->name(), getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path Write(const std::string& name, const std::string& content) const {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }

  fs::path dir_;
};

// Axis-aligned box [lo, hi] as 8 vertices and 12 outward-facing triangles.
TriangleMesh Box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  TriangleMesh m;
  for (int k = 0; k < 8; ++k) {
    m.vertices.emplace_back(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

TriangleMesh Append(TriangleMesh a, const TriangleMesh& b) {
  const int base = static_cast<int>(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (const Eigen::Vector3i& t : b.triangles) a.triangles.emplace_back(t + Eigen::Vector3i::Constant(base));
  return a;
}

std::string BinaryStl(const TriangleMesh& m) {
  std::string out(80, ' ');
  const uint32_t n = static_cast<uint32_t>(m.triangles.size());
  out.append(reinterpret_cast<const char*>(&n), 4);
  for (const Eigen::Vector3i& t : m.triangles) {
    float f[12] = {0, 0, 0};
    for (int c = 0; c < 3; ++c) {
      for (int d = 0; d < 3; ++d) f[3 + 3 * c + d] = static_cast<float>(m.vertices[t[c]][d]);
    }
    out.append(reinterpret_cast<const char*>(f), sizeof f);
    out.append(2, '\0');
  }
  return out;
}

std::string AsciiStl(const TriangleMesh& m) {
  std::string out = "solid test part\n";
  for (const Eigen::Vector3i& t : m.triangles) {
    out += "  facet normal 0 0 0\n    outer loop\n";
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d& v = m.vertices[t[c]];
      out += fmt::format("      vertex {} {} {}\n", v.x(), v.y(), v.z());
    }
    out += "    endloop\n  endfacet\n";
  }
  return out + "endsolid test part\n";
}

std::string ErrorOf(const fs::path& p) {
  try {
    ReadMesh(p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

bool Has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// ---- Reading -------------------------------------------------------------------------------

using ReadMeshTest = TempDir;

TEST_F(ReadMeshTest, ObjWithTwoGroupsAQuadAndATriangleGivesThreeTriangles) {
  const fs::path p = Write("part.obj",
                           "# two groups\n"
                           "o part\n"
                           "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                           "vn 0 0 1\nvt 0 0\n"
                           "g base\n"
                           "f 1/1/1 2/1/1 3/1/1 4/1/1\n"
                           "g roof\n"
                           "v 0.5 0.5 1\n"
                           "f 1//1 2//1 5//1\n");
  const TriangleMesh m = ReadMesh(p);
  EXPECT_EQ(m.vertices.size(), 5u);
  ASSERT_EQ(m.triangles.size(), 3u);
  EXPECT_EQ(m.triangles[0], Eigen::Vector3i(0, 1, 2));  // fan of the quad
  EXPECT_EQ(m.triangles[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(m.triangles[2], Eigen::Vector3i(0, 1, 4));
}

TEST_F(ReadMeshTest, ObjNegativeIndicesCountBackFromTheLastVertex) {
  const TriangleMesh m = ReadMesh(Write("rel.OBJ", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 0 0 1\nf -4 -1 -3\n"));
  ASSERT_EQ(m.triangles.size(), 2u);
  EXPECT_EQ(m.triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(m.triangles[1], Eigen::Vector3i(0, 3, 1));
}

TEST_F(ReadMeshTest, ObjFaceWithMoreThan255VerticesIsFanTriangulated) {
  // ObjReader stores face sizes in a byte; the reader must not depend on that.
  const int n = 300;
  std::string text, face = "f";
  for (int k = 0; k < n; ++k) {
    text += fmt::format("v {} {} 0\n", std::cos(2 * M_PI * k / n), std::sin(2 * M_PI * k / n));
    face += fmt::format(" {}", k + 1);
  }
  const TriangleMesh m = ReadMesh(Write("disc.obj", text + face + "\n"));
  EXPECT_EQ(m.triangles.size(), static_cast<size_t>(n - 2));
}

TEST_F(ReadMeshTest, BinaryStlRoundTripsAndWeldsCorners) {
  const TriangleMesh cube = Box({0, 0, 0}, {1, 2, 3});
  const TriangleMesh m = ReadMesh(Write("cube.stl", BinaryStl(cube)));
  EXPECT_EQ(m.triangles.size(), 12u);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_TRUE(Bounds(m).isApprox(Bounds(cube), kFloatTol));
}

TEST_F(ReadMeshTest, BinaryStlWhoseHeaderStartsWithSolidIsStillBinary) {
  std::string data = BinaryStl(Box({0, 0, 0}, {1, 1, 1}));
  data.replace(0, 5, "solid");
  EXPECT_EQ(ReadMesh(Write("cube.stl", data)).triangles.size(), 12u);
}

TEST_F(ReadMeshTest, AsciiStlIsReadWithUppercaseExtension) {
  const TriangleMesh m = ReadMesh(Write("cube.STL", AsciiStl(Box({-1, -1, 0}, {1, 1, 0.5}))));
  EXPECT_EQ(m.triangles.size(), 12u);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_NEAR(Bounds(m).max().z(), 0.5, kExactTol);
}

TEST_F(ReadMeshTest, MissingFileMessageContainsThePath) {
  const fs::path p = dir_ / "nope.obj";
  const std::string e = ErrorOf(p);
  EXPECT_TRUE(Has(e, p.string() + ": file not found")) << e;
}

TEST_F(ReadMeshTest, UnknownExtensionIsNamed) {
  const fs::path p = Write("part.ply", "ply\n");
  const std::string e = ErrorOf(p);
  EXPECT_TRUE(Has(e, p.string() + ": unknown mesh extension '.ply'")) << e;
}

TEST_F(ReadMeshTest, ObjFaceIndexOutOfRangeIsReported) {
  const fs::path p = Write("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n");
  const std::string e = ErrorOf(p);
  EXPECT_TRUE(Has(e, p.string() + ": face 2: vertex index 9 out of range")) << e;
}

TEST_F(ReadMeshTest, ObjGarbageIndexIsReported) {
  const std::string e = ErrorOf(Write("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 two 3\n"));
  EXPECT_TRUE(Has(e, "face 1: vertex index 0 out of range")) << e;
}

TEST_F(ReadMeshTest, ObjWithoutFacesHasNoTriangles) {
  const fs::path p = Write("points.obj", "v 0 0 0\nv 1 0 0\n");
  EXPECT_TRUE(Has(ErrorOf(p), p.string() + ": no triangles")) << ErrorOf(p);
}

TEST_F(ReadMeshTest, AsciiStlMissingCoordinateNamesTheLine) {
  const fs::path p = Write("bad.stl",
                           "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\nvertex 0 1 0\n"
                           "endloop\nendfacet\nendsolid x\n");
  const std::string e = ErrorOf(p);
  EXPECT_TRUE(Has(e, p.string() + ": line 5: expected 'vertex x y z'")) << e;
}

TEST_F(ReadMeshTest, AsciiStlWithoutEndsolidIsTruncated) {
  const std::string e = ErrorOf(Write("cut.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"));
  EXPECT_TRUE(Has(e, "unexpected end of file")) << e;
}

TEST_F(ReadMeshTest, TruncatedBinaryStlReportsSizes) {
  std::string data = BinaryStl(Box({0, 0, 0}, {1, 1, 1}));
  data.resize(data.size() - 10);
  const std::string e = ErrorOf(Write("cut.stl", data));
  EXPECT_TRUE(Has(e, "binary header says 12 triangles (684 bytes) but the file has 674 bytes")) << e;
}

TEST_F(ReadMeshTest, NonFiniteStlCoordinateIsRejected) {
  TriangleMesh m = Box({0, 0, 0}, {1, 1, 1});
  m.vertices[3].x() = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(Has(ErrorOf(Write("inf.stl", BinaryStl(m))), "non-finite coordinate"));
}

// ---- Transforms and footprints -------------------------------------------------------------

TEST(Mesh, ScaleThenTranslateMovesBounds) {
  TriangleMesh m = Box({0, 0, 0}, {1, 1, 1});
  ScaleMesh(m, {0.001, 0.002, 0.003});
  TranslateMesh(m, {1, 0, 0});
  const Eigen::AlignedBox3d b = Bounds(m);
  EXPECT_TRUE(b.min().isApprox(Eigen::Vector3d(1, 0, 0), kExactTol));
  EXPECT_TRUE(b.max().isApprox(Eigen::Vector3d(1.001, 0.002, 0.003), kExactTol));
}

TEST(Footprint, UnitCubeIsTheUnitSquare) {
  const PolygonSet f = Footprint(Box({0, 0, 0}, {1, 1, 1}));
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].outer.size(), 4u);
  EXPECT_TRUE(f[0].holes.empty());
  EXPECT_NEAR(Area(f), 1.0, kAreaTol);
  const Rect2 b = BoundingBox(f);
  EXPECT_NEAR(b.x_min, 0, kAreaTol);
  EXPECT_NEAR(b.y_max, 1, kAreaTol);
}

TEST(Footprint, ThroughHoleOfAFrameIsKept) {
  // Four bars around a 0.4 x 0.4 opening in a 1 x 1 frame.
  TriangleMesh frame = Box({0, 0, 0}, {1, 0.3, 0.1});
  frame = Append(frame, Box({0, 0.7, 0}, {1, 1, 0.1}));
  frame = Append(frame, Box({0, 0.3, 0}, {0.3, 0.7, 0.1}));
  frame = Append(frame, Box({0.7, 0.3, 0}, {1, 0.7, 0.1}));
  const PolygonSet f = Footprint(frame);
  ASSERT_EQ(f.size(), 1u);
  ASSERT_EQ(f[0].holes.size(), 1u);
  EXPECT_NEAR(Area(f), 1 - 0.16, kAreaTol);
  EXPECT_FALSE(Contains(f, Point2(0.5, 0.5)));
}

TEST(Footprint, HairlineCrackBetweenUnweldedFacetsIsClosed) {
  // Two plates 0.5 um apart, as when an exporter does not weld the vertices of a seam.
  const TriangleMesh m = Append(Box({0, 0, 0}, {0.5, 1, 0.1}), Box({0.5 + 5e-7, 0, 0}, {1, 1, 0.1}));
  const PolygonSet f = Footprint(m);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_TRUE(f[0].holes.empty());
  EXPECT_EQ(f[0].outer.size(), 4u);
  EXPECT_NEAR(Area(f), 1.0, 1e-6);  // the closed crack adds its own 0.5 um x 1 m
}

TEST(Footprint, BlindPocketDoesNotMakeAHole) {
  // A plate with a block on top: the union is the plate; nothing goes through.
  const TriangleMesh m = Append(Box({0, 0, 0}, {1, 1, 0.1}), Box({0.4, 0.4, 0.1}, {0.6, 0.6, 0.3}));
  const PolygonSet f = Footprint(m);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_TRUE(f[0].holes.empty());
}

TEST(Footprint, HexnutTestMeshHasA24GonHole) {
  TriangleMesh nut = ReadMesh(TestData("hexnut.stl"));
  ScaleMesh(nut, Eigen::Vector3d::Constant(0.001));
  const PolygonSet f = Footprint(nut, 0.0001);
  ASSERT_EQ(f.size(), 1u);
  ASSERT_EQ(f[0].holes.size(), 1u);
  EXPECT_EQ(f[0].outer.size(), 6u);
  EXPECT_EQ(f[0].holes[0].size(), 24u);
  // Hexagon 30 mm across flats: 2 sqrt(3) (15 mm)^2; 24-gon of radius 6 mm: 12 (6 mm)^2 sin(15 deg).
  const double hex = 2 * std::sqrt(3.0) * 0.015 * 0.015;
  const double hole = 12 * 0.006 * 0.006 * std::sin(M_PI / 12);
  EXPECT_NEAR(Area(f), hex - hole, 1e-8);  // float32 coordinates in the file
  EXPECT_NEAR(Bounds(nut).sizes().z(), 0.010, kFloatTol);
}

TEST(Footprint, BracketTestMeshIsAnLOf60By40Millimetres) {
  TriangleMesh bracket = ReadMesh(TestData("bracket.obj"));
  EXPECT_EQ(bracket.triangles.size(), 4u + 2 * 2 + 6 * 2);  // 4 triangles, 2 top quads, 6 side quads
  ScaleMesh(bracket, Eigen::Vector3d::Constant(0.001));
  const PolygonSet f = Footprint(bracket);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].outer.size(), 6u);
  EXPECT_NEAR(Area(f), 0.060 * 0.012 + 0.012 * 0.028, 1e-8);
  EXPECT_NEAR(Bounds(bracket).sizes().z(), 0.015, kFloatTol);
  EXPECT_EQ(ConvexDecomposition(f).size(), 2u);
}

// ---- Prisms --------------------------------------------------------------------------------

TEST(ClipToPrisms, CubeSplitIntoTwoHalfBoxes) {
  const TriangleMesh cube = Box({0, 0, 0}, {1, 1, 1});
  const std::vector<Ring> halves = {{{0, 0}, {0.5, 0}, {0.5, 1}, {0, 1}}, {{0.5, 0}, {1, 0}, {1, 1}, {0.5, 1}}};
  const auto pieces = ClipToPrisms(cube, halves);
  ASSERT_EQ(pieces.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    ASSERT_GE(pieces[k].size(), 8u) << "piece " << k;
    Eigen::AlignedBox3d b;
    for (const Eigen::Vector3d& p : pieces[k]) b.extend(p);
    const double x0 = 0.5 * k;
    EXPECT_TRUE(b.min().isApprox(Eigen::Vector3d(x0, 0, 0), kExactTol)) << b.min().transpose();
    EXPECT_TRUE(b.max().isApprox(Eigen::Vector3d(x0 + 0.5, 1, 1), kExactTol)) << b.max().transpose();
    // All eight corners of the half box are present.
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner(c & 1 ? x0 + 0.5 : x0, c & 2 ? 1 : 0, c & 4 ? 1 : 0);
      bool found = false;
      for (const Eigen::Vector3d& p : pieces[k]) found = found || (p - corner).norm() < kExactTol;
      EXPECT_TRUE(found) << "piece " << k << " lacks corner " << corner.transpose();
    }
  }
}

TEST(ClipToPrisms, PieceOutsideTheMeshComesBackEmpty) {
  const auto pieces = ClipToPrisms(Box({0, 0, 0}, {1, 1, 1}), {{{2, 2}, {3, 2}, {3, 3}}});
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_TRUE(pieces[0].empty());
}

TEST(ClipToPrisms, FlatMeshHasNoVerticalExtent) {
  TriangleMesh sheet;
  sheet.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  sheet.triangles = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_TRUE(ClipToPrisms(sheet, {{{0, 0}, {1, 0}, {1, 1}, {0, 1}}})[0].empty());
}

}  // namespace
}  // namespace form2fit::geometry
