#include "form2fit/kits/kit_model.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "form2fit/common/data_dir.h"
#include "form2fit/common/error.h"
#include "form2fit/common/strings.h"
#include "form2fit/geometry/convex_decomposition.h"
#include "form2fit/geometry/mesh.h"
#include "form2fit/geometry/shape_analysis.h"

namespace form2fit::kits {
namespace {

namespace g = geometry;
constexpr double kMm = 1e-3;
constexpr double kDeg = M_PI / 180.0;
/// Outline simplification before convex decomposition: 0.3 mm, below a 2 mm heightmap pixel.
constexpr double kPieceSimplifyTolerance = 0.0003;
/// Collision pieces may bridge concavities about 1 mm deep: every piece costs contacts (and
/// MuJoCo's constraint memory grows with their square), a 1 mm sliver changes no fit.
constexpr double kPieceConcavity = 0.001;
/// Mesh footprints are simplified at 0.5 mm (a CAD export may carry thousands of tiny edges).
constexpr double kMeshFootprintTolerance = 0.0005;
/// Areas below this (m^2, i.e. 0.01 mm^2) count as "no overlap" after Clipper's rounding.
constexpr double kAreaEps = 1e-8;

g::Ring ParseRing(const JsonField& f) {
  f.ExpectArray(3);
  g::Ring ring;
  const double lim = kMaxKitExtent / kMm;
  for (size_t i = 0; i < f.size(); ++i) {
    JsonField p = f.At(i);
    p.ExpectArray(2);
    ring.emplace_back(p.At(size_t{0}).NumberIn(-lim, lim) * kMm, p.At(size_t{1}).NumberIn(-lim, lim) * kMm);
  }
  if (!g::IsSimple(ring)) f.Fail("outline crosses itself");
  if (std::fabs(g::SignedArea(ring)) < 1e-6) f.Fail("outline has (near) zero area");
  return ring;
}

std::vector<std::vector<Eigen::Vector3d>> ExtrudePieces(const g::PolygonSet& footprint, double height) {
  std::vector<std::vector<Eigen::Vector3d>> pieces;
  g::PolygonSet simplified;
  for (const auto& p : footprint) simplified.push_back(g::Simplify(p, kPieceSimplifyTolerance));
  for (const g::Ring& ring : g::ApproximateConvexDecomposition(simplified, kPieceConcavity)) {
    std::vector<Eigen::Vector3d> pts;
    for (const auto& v : ring) {
      pts.emplace_back(v.x(), v.y(), 0.0);
      pts.emplace_back(v.x(), v.y(), height);
    }
    pieces.push_back(std::move(pts));
  }
  return pieces;
}

/// Highest point of the mesh surface above (x, y), or -inf if no triangle covers it.
double TopHeightAt(const g::TriangleMesh& mesh, const g::Point2& xy) {
  double best = -std::numeric_limits<double>::infinity();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    const double d = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (std::fabs(d) < 1e-14) continue;
    const double l1 = ((xy.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (xy.y() - a.y())) / d;
    const double l2 = ((b.x() - a.x()) * (xy.y() - a.y()) - (xy.x() - a.x()) * (b.y() - a.y())) / d;
    if (l1 < 0 || l2 < 0 || l1 + l2 > 1) continue;
    best = std::max(best, a.z() + l1 * (b.z() - a.z()) + l2 * (c.z() - a.z()));
  }
  return best;
}

}  // namespace

g::TriangleMesh ImportMesh(const std::filesystem::path& mesh_path, const MeshImport& import) {
  g::TriangleMesh mesh = g::ReadMesh(mesh_path);
  for (auto& v : mesh.vertices) {
    if (import.up == 'y') v = Eigen::Vector3d(v.x(), -v.z(), v.y());  // +90 degrees about x
    else if (import.up == 'x') v = Eigen::Vector3d(-v.z(), v.y(), v.x());  // -90 degrees about y
    else if (import.up != 'z') throw InputError(fmt::format("{}: up axis must be x, y or z, got '{}'", mesh_path.string(), import.up));
  }
  g::ScaleMesh(mesh, import.scale);
  // Geometry (Clipper) has a range; a vertex beyond it is a corrupt file or an absurd scale. Parts
  // of a sane size but too large for a kit are refused later, where the kit is laid out.
  for (size_t i = 0; i < mesh.vertices.size(); ++i)
    if (!(mesh.vertices[i].cwiseAbs().maxCoeff() <= g::kMaxCoordinate))
      throw InputError(fmt::format("{}: vertex {} is at ({:.4g}, {:.4g}, {:.4g}) m after scaling by [{}, {}, {}], beyond the {:.0g} m geometry handles",
                                   mesh_path.string(), i, mesh.vertices[i].x(), mesh.vertices[i].y(), mesh.vertices[i].z(), import.scale.x(),
                                   import.scale.y(), import.scale.z(), g::kMaxCoordinate));
  return mesh;
}

namespace {

// ObjectFromMesh's body, on the imported mesh.
ObjectModel ObjectFromMeshGeometry(const std::string& name, const std::filesystem::path& mesh_path, g::TriangleMesh mesh,
                                   double gray, int symmetry) {
  g::PolygonSet footprint = g::Footprint(mesh, kMeshFootprintTolerance);
  if (footprint.empty() || g::Area(footprint) < 1e-6)
    throw InputError(fmt::format("{}: footprint is empty or under 1 mm^2 after scaling", mesh_path.string()));
  const Eigen::AlignedBox3d box = g::Bounds(mesh);
  const g::Point2 c = g::Centroid(footprint);
  g::TranslateMesh(mesh, Eigen::Vector3d(-c.x(), -c.y(), -box.min().z()));
  ObjectModel o;
  o.name = name;
  o.source = std::filesystem::weakly_canonical(mesh_path).string();
  o.footprint = g::Transformed(footprint, g::Pose2{-c.x(), -c.y(), 0});
  o.height = box.max().z() - box.min().z();
  if (o.height < 1e-3)
    throw InputError(fmt::format("{}: part is flat (height {:.3f} mm); need at least 1 mm", mesh_path.string(), o.height / kMm));
  o.gray = gray;
  o.outline_symmetry = g::EstimateRotationalSymmetry(o.footprint);
  o.symmetry = symmetry >= 0 ? symmetry : o.outline_symmetry;
  g::PolygonSet simplified;
  for (const auto& p : o.footprint) simplified.push_back(g::Simplify(p, kPieceSimplifyTolerance));
  for (auto& piece : g::ClipToPrisms(mesh, g::ApproximateConvexDecomposition(simplified, kPieceConcavity)))
    if (piece.size() >= 4) o.pieces.push_back(std::move(piece));
  if (o.pieces.empty()) throw InputError(fmt::format("{}: no collision pieces could be built", mesh_path.string()));
  const g::Point2 s = g::InteriorPoint(o.footprint);
  double top = TopHeightAt(mesh, s);
  o.suction_point_O = Eigen::Vector3d(s.x(), s.y(), std::isfinite(top) ? top : o.height);
  return o;
}

}  // namespace

ObjectModel ObjectFromMesh(const std::string& name, const std::filesystem::path& mesh_path, const MeshImport& import,
                           double gray, int symmetry) {
  try {
    return ObjectFromMeshGeometry(name, mesh_path, ImportMesh(mesh_path, import), gray, symmetry);
  } catch (const g::GeometryError& e) {  // a degenerate mesh: name it
    throw InputError(fmt::format("{}: {}", mesh_path.string(), e.what()));
  }
}

ObjectModel ParseObject(const JsonField& entry, const std::string& name, const std::filesystem::path& base_dir) {
  entry.ExpectObject();
  Json merged = entry.json();
  if (entry.Has("file")) {
    const std::filesystem::path file = base_dir / entry.At("file").String();
    Json base = ReadJsonFile(file);
    base.merge_patch(entry.json());
    base.erase("file");
    merged = base;
  }
  const JsonField f(merged, entry.context(), entry.path());
  const double gray = f.Has("gray") ? f.At("gray").NumberIn(0, 1) : 0.8;
  int symmetry = -1;
  if (f.Has("symmetry")) {
    symmetry = f.At("symmetry").Integer();
    if (symmetry < 0 || symmetry > 64) f.At("symmetry").Fail(fmt::format("must be 0 (continuous) or 1..64, got {}", symmetry));
  }
  ObjectModel o;
  if (f.Has("mesh")) {
    MeshImport import;
    if (f.Has("scale")) {
      JsonField s = f.At("scale");
      s.ExpectArray(3);
      for (int i = 0; i < 3; ++i) {
        import.scale[i] = s.At(size_t(i)).Number();
        if (!(import.scale[i] > 0)) s.At(size_t(i)).Fail(fmt::format("must be > 0, got {}", import.scale[i]));
      }
    }
    if (f.Has("up")) {
      const std::string up = f.At("up").String();
      if (up != "x" && up != "y" && up != "z") f.At("up").Fail(fmt::format("must be \"x\", \"y\" or \"z\", got \"{}\"", up));
      import.up = up[0];
    }
    o = ObjectFromMesh(name, base_dir / f.At("mesh").String(), import, gray, symmetry);
  } else {
    g::Polygon poly;
    poly.outer = ParseRing(f.At("outline_mm"));
    if (f.Has("holes_mm")) {
      JsonField holes = f.At("holes_mm");
      holes.ExpectArray();
      for (size_t i = 0; i < holes.size(); ++i) poly.holes.push_back(ParseRing(holes.At(i)));
    }
    poly = g::Normalized(poly);
    // Holes must lie inside the outline and apart: then the filled area is outer minus holes.
    if (!poly.holes.empty() && std::fabs(g::Area(g::Union({poly})) - g::Area(poly)) > kAreaEps)
      f.At("holes_mm").Fail("holes must lie inside the outline and not overlap");
    const double height = f.At("height_mm").Number() * kMm;
    if (!(height > 0)) f.At("height_mm").Fail(fmt::format("must be > 0, got {}", height / kMm));
    const g::Point2 c = g::Centroid(poly);
    const g::Pose2 recentre{-c.x(), -c.y(), 0};
    o.name = name;
    o.source = "outline";
    o.footprint = {g::Transformed(poly, recentre)};
    o.height = height;
    o.gray = gray;
    o.outline_symmetry = g::EstimateRotationalSymmetry(o.footprint);
    o.symmetry = symmetry >= 0 ? symmetry : o.outline_symmetry;
    o.pieces = ExtrudePieces(o.footprint, height);
    const g::Point2 s = g::InteriorPoint(o.footprint);
    o.suction_point_O = Eigen::Vector3d(s.x(), s.y(), height);
    if (f.Has("markings")) {
      JsonField ms = f.At("markings");
      ms.ExpectArray();
      for (size_t i = 0; i < ms.size(); ++i) {
        Marking m;
        m.outline = g::Transformed(g::Normalized(g::Polygon{ParseRing(ms.At(i).At("outline_mm")), {}}), recentre);
        m.gray = ms.At(i).Has("gray") ? ms.At(i).At("gray").NumberIn(0, 1) : 0.3;
        if (g::Area(g::Difference({m.outline}, o.footprint)) > 1e-7)
          ms.At(i).At("outline_mm").Fail("marking must lie on the object's top face");
        o.markings.push_back(std::move(m));
      }
    }
  }
  if (f.Has("density_kg_m3")) {
    o.density = f.At("density_kg_m3").Number();
    if (!(o.density > 50 && o.density < 20000)) f.At("density_kg_m3").Fail(fmt::format("must be in (50, 20000), got {}", o.density));
  }
  return o;
}

g::PolygonSet KitModel::CavityFloorOutline(int slot) const {
  const SlotModel& s = slots.at(slot);
  return g::Offset(g::Transformed(objects.at(s.object).footprint, s.X_KH), clearance);
}

g::PolygonSet KitModel::CavityTopOutline(int slot) const {
  return g::Offset(CavityFloorOutline(slot), draft);
}

g::Polygon KitModel::PlateOutline() const { return g::MakeRectangle(plate_width, plate_depth); }

double KitModel::BoundingRadius() const { return std::hypot(plate_width, plate_depth) / 2; }

namespace {
KitModel ParseKitFields(const Json& json, const std::string& context, const std::filesystem::path& base_dir,
                        const g::Workspace& workspace);
}  // namespace

KitModel ParseKit(const Json& json, const std::string& context, const std::filesystem::path& base_dir,
                  const g::Workspace& workspace) {
  try {
    return ParseKitFields(json, context, base_dir, workspace);
  } catch (const g::GeometryError& e) {  // outlines Clipper cannot resolve: name the file
    throw InputError(fmt::format("{}: {}", context, e.what()));
  }
}

namespace {
KitModel ParseKitFields(const Json& json, const std::string& context, const std::filesystem::path& base_dir,
                        const g::Workspace& workspace) {
  const JsonField root(json, context, "");
  root.ExpectObject();
  KitModel kit;
  kit.name = root.At("name").String();
  if (kit.name.empty() || kit.name.find(',') != std::string::npos) root.At("name").Fail("must be non-empty and contain no comma");
  kit.description = root.Has("description") ? root.At("description").String() : "";
  const JsonField plate = root.At("plate");
  const JsonField size = plate.At("size_mm");
  size.ExpectArray(2);
  kit.plate_width = size.At(size_t{0}).NumberIn(-kMaxKitExtent / kMm, kMaxKitExtent / kMm) * kMm;
  kit.plate_depth = size.At(size_t{1}).NumberIn(-kMaxKitExtent / kMm, kMaxKitExtent / kMm) * kMm;
  if (!(kit.plate_width > 0)) size.At(size_t{0}).Fail("must be > 0");
  if (!(kit.plate_depth > 0)) size.At(size_t{1}).Fail("must be > 0");
  kit.thickness = plate.At("thickness_mm").NumberIn(-kMaxKitExtent / kMm, kMaxKitExtent / kMm) * kMm;
  if (!(kit.thickness > 0)) plate.At("thickness_mm").Fail(fmt::format("must be > 0, got {}", kit.thickness / kMm));
  if (plate.Has("gray")) kit.plate_gray = plate.At("gray").NumberIn(0, 1);
  if (root.Has("clearance_mm")) kit.clearance = root.At("clearance_mm").NumberIn(0.2, 20) * kMm;
  if (root.Has("draft_mm")) kit.draft = root.At("draft_mm").NumberIn(0, 20) * kMm;

  const JsonField objs = root.At("objects");
  objs.ExpectObject();
  if (objs.json().empty()) objs.Fail("must define at least one object");
  std::vector<std::string> names;
  for (auto it = objs.json().begin(); it != objs.json().end(); ++it) {
    names.push_back(it.key());
    kit.objects.push_back(ParseObject(objs.At(it.key()), it.key(), base_dir));
  }

  ProblemList problems(context);
  const JsonField slots = root.At("slots");
  slots.ExpectArray(1);
  for (size_t i = 0; i < slots.size(); ++i) {
    const JsonField s = slots.At(i);
    SlotModel slot;
    const std::string obj = s.At("object").String();
    auto it = std::find(names.begin(), names.end(), obj);
    if (it == names.end()) s.At("object").Fail(fmt::format("unknown object '{}'", obj));
    slot.object = int(it - names.begin());
    const JsonField pose = s.At("pose");
    pose.ExpectArray(3);
    slot.X_KH = g::Pose2{pose.At(size_t{0}).NumberIn(-kMaxKitExtent / kMm, kMaxKitExtent / kMm) * kMm,
                         pose.At(size_t{1}).NumberIn(-kMaxKitExtent / kMm, kMaxKitExtent / kMm) * kMm,
                         g::WrapAngle(pose.At(size_t{2}).NumberIn(-3600, 3600) * kDeg)};
    slot.depth = s.At("depth_mm").Number() * kMm;
    if (!(slot.depth > 0 && slot.depth < kit.thickness - 1e-3))
      s.At("depth_mm").Fail(fmt::format("must be in (0, plate thickness - 1 mm = {:.1f}), got {}", kit.thickness / kMm - 1, slot.depth / kMm));
    slot.layer = s.Has("layer") ? s.At("layer").Integer() : 0;
    if (slot.layer < 0 || slot.layer > kMaxLayer) s.At("layer").Fail(fmt::format("must be in [0, {}], got {}", kMaxLayer, slot.layer));
    kit.slots.push_back(slot);
  }

  // Geometry: every cavity inside the plate with a wall, cavities of one layer apart.
  const g::PolygonSet plate_inner = g::Offset({kit.PlateOutline()}, -kMinWall, true);
  std::vector<g::PolygonSet> tops;
  for (size_t i = 0; i < kit.slots.size(); ++i) tops.push_back(kit.CavityTopOutline(int(i)));
  for (size_t i = 0; i < kit.slots.size(); ++i) {
    const double outside = g::Area(g::Difference(tops[i], plate_inner));
    if (outside > kAreaEps)
      problems.Add(fmt::format("slots[{}]", i),
                   fmt::format("cavity for '{}' (with clearance, draft and a {} mm wall) crosses the plate edge by {:.1f} mm^2",
                               names[kit.slots[i].object], kMinWall / kMm, outside / (kMm * kMm)));
    for (size_t j = 0; j < i; ++j) {
      if (kit.slots[i].layer != kit.slots[j].layer) continue;
      const double overlap = g::Area(g::Intersection(g::Offset(tops[i], kMinWall / 2), g::Offset(tops[j], kMinWall / 2)));
      if (overlap > kAreaEps)
        problems.Add(fmt::format("slots[{}]", i),
                     fmt::format("cavity overlaps slots[{}] or leaves a wall under {} mm between them", j, kMinWall / kMm));
    }
  }
  // Seats, layer by layer (layer L needs the final seats of layer L-1): layer 0 rests on its cavity
  // floor; a layer-L object rests on the tops of the layer L-1 objects beneath it, and on its own
  // cavity's floor where its footprint reaches beyond every deeper cavity.
  for (auto& s : kit.slots) s.seat_z = kit.thickness - s.depth;
  for (int layer = 1; layer <= kMaxLayer; ++layer)
    for (size_t i = 0; i < kit.slots.size(); ++i) {
      SlotModel& s = kit.slots[i];
      if (s.layer != layer) continue;
      const g::PolygonSet here = g::Transformed(kit.objects[s.object].footprint, s.X_KH);
      g::PolygonSet deeper;
      double seat = -1;
      for (size_t j = 0; j < kit.slots.size(); ++j) {
        const SlotModel& below = kit.slots[j];
        if (below.depth > s.depth) deeper = g::Union(deeper, kit.CavityFloorOutline(int(j)));
        if (below.layer != layer - 1) continue;
        if (g::Area(g::Intersection(here, g::Transformed(kit.objects[below.object].footprint, below.X_KH))) < kAreaEps) continue;
        seat = std::max(seat, below.seat_z + kit.objects[below.object].height);
      }
      if (seat < 0) {
        problems.Add(fmt::format("slots[{}].layer", i), fmt::format("layer {} slot has no layer {} slot under it", layer, layer - 1));
        continue;
      }
      if (g::Area(g::Difference(here, deeper)) > kAreaEps) seat = std::max(seat, kit.thickness - s.depth);
      s.seat_z = seat;
    }

  if (root.Has("train_slots")) {
    const JsonField ts = root.At("train_slots");
    ts.ExpectArray(1);
    for (size_t i = 0; i < ts.size(); ++i) {
      int v = ts.At(i).Integer();
      if (v < 0 || v >= int(kit.slots.size())) ts.At(i).Fail(fmt::format("no slot {} (kit has {})", v, kit.slots.size()));
      kit.train_slots.push_back(v);
    }
  } else {
    for (size_t i = 0; i < kit.slots.size(); ++i) kit.train_slots.push_back(int(i));
  }

  const g::Rect2 half = workspace.kit_half();
  if (2 * kit.BoundingRadius() > std::min(half.width(), half.height()))
    problems.Add("plate.size_mm", fmt::format("plate diagonal {:.0f} mm does not fit the {:.0f} x {:.0f} mm kit half at every yaw",
                                              2 * kit.BoundingRadius() / kMm, half.width() / kMm, half.height() / kMm));
  problems.ThrowIfAny();
  return kit;
}
}  // namespace

KitModel LoadKit(const std::filesystem::path& path, const g::Workspace& workspace) {
  KitModel kit = ParseKit(ReadJsonFile(path), path.string(), path.parent_path(), workspace);
  kit.path = path;
  return kit;
}

std::filesystem::path KitLibraryDir() {
  if (const char* env = std::getenv("FORM2FIT_KITS")) return env;
  return DataDir() / "kits";
}

std::vector<std::string> ListKits() {
  std::vector<std::string> names;
  const auto dir = KitLibraryDir();
  if (!std::filesystem::is_directory(dir)) throw MissingFileError(fmt::format("{}: kit library folder not found", dir.string()));
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::filesystem::path ResolveKit(const std::string& name_or_path) {
  const bool looks_like_path = name_or_path.find('/') != std::string::npos ||
                               std::filesystem::path(name_or_path).extension() == ".json";
  if (looks_like_path) {
    if (!std::filesystem::exists(name_or_path)) throw MissingFileError(fmt::format("{}: kit file not found", name_or_path));
    return name_or_path;
  }
  const auto p = KitLibraryDir() / (name_or_path + ".json");
  if (!std::filesystem::exists(p)) {
    std::string known;
    for (const auto& n : ListKits()) known += (known.empty() ? "" : ", ") + n;
    throw InputError(fmt::format("unknown kit '{}' (library {}: {})", name_or_path, KitLibraryDir().string(), known));
  }
  return p;
}

std::vector<KitModel> LoadKits(const std::string& comma_list, const g::Workspace& workspace) {
  std::vector<KitModel> kits;
  for (const std::string& item : SplitCommaList(comma_list)) {
    if (item.empty()) throw InputError(fmt::format("--kit '{}': empty kit name in the list", comma_list));
    kits.push_back(LoadKit(ResolveKit(item), workspace));
  }
  return kits;
}

Json KitSummary(const KitModel& kit) {
  Json j;
  j["name"] = kit.name;
  j["description"] = kit.description;
  j["path"] = kit.path.string();
  j["plate_mm"] = {kit.plate_width / kMm, kit.plate_depth / kMm, kit.thickness / kMm};
  j["clearance_mm"] = kit.clearance / kMm;
  j["draft_mm"] = kit.draft / kMm;
  for (const auto& o : kit.objects) {
    const g::Rect2 b = g::BoundingBox(o.footprint);
    j["objects"].push_back({{"name", o.name},
                            {"source", o.source},
                            {"size_mm", {b.width() / kMm, b.height() / kMm, o.height / kMm}},
                            {"area_mm2", g::Area(o.footprint) / (kMm * kMm)},
                            {"symmetry", o.symmetry},
                            {"collision_pieces", o.pieces.size()},
                            {"markings", o.markings.size()}});
  }
  for (size_t i = 0; i < kit.slots.size(); ++i) {
    const auto& s = kit.slots[i];
    j["slots"].push_back({{"object", kit.objects[s.object].name},
                          {"pose", {s.X_KH.x / kMm, s.X_KH.y / kMm, s.X_KH.yaw / kDeg}},
                          {"depth_mm", s.depth / kMm},
                          {"layer", s.layer},
                          {"seat_mm", s.seat_z / kMm},
                          {"train", std::find(kit.train_slots.begin(), kit.train_slots.end(), int(i)) != kit.train_slots.end()}});
  }
  return j;
}

}  // namespace form2fit::kits
