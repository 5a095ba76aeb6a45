#include "form2fit/sim/world.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/convex_decomposition.h"
#include "form2fit/kits/kit_geometry.h"

namespace form2fit::sim {
namespace {
namespace g = geometry;

/// Decals stand this far (metres) above the object's top so the camera and the suction ray see them.
constexpr double kDecalLift = 0.0003;
/// Decal thickness below the top face (metres).
constexpr double kDecalDepth = 0.0005;

std::string Vertices(const std::vector<Eigen::Vector3d>& pts) {
  std::string s;
  s.reserve(pts.size() * 30);
  for (const auto& p : pts) s += fmt::format("{:.6f} {:.6f} {:.6f} ", p.x(), p.y(), p.z());
  return s;
}

std::string Quat(double yaw) { return fmt::format("{:.9f} 0 0 {:.9f}", std::cos(yaw / 2), std::sin(yaw / 2)); }

std::string Rgba(double gray) { return fmt::format("{:.4f} {:.4f} {:.4f} 1", gray, gray, gray); }

}  // namespace

std::string BuildMjcf(const Scene& scene, const PhysicsOptions& options) {
  std::ostringstream assets, bodies;
  // Mesh assets per kit k: its plate pieces, and the collision and decal pieces of its object types.
  auto kit_key = [&](int k) { return fmt::format("k{}", k); };
  // decal_pieces[k][o][m]: how many convex pieces marking m of object type o of kit k became.
  std::vector<std::vector<std::vector<size_t>>> decal_pieces(scene.kits.size());
  for (size_t k = 0; k < scene.kits.size(); ++k) {
    const kits::KitModel& kit = scene.kits[k];
    const std::vector<kits::ConvexPiece> plate = kits::BuildPlatePieces(kit);
    bodies << fmt::format("    <body name=\"kit{}\" pos=\"{:.6f} {:.6f} 0\" quat=\"{}\">\n", k, scene.X_WK[k].x, scene.X_WK[k].y,
                          Quat(scene.X_WK[k].yaw));
    for (size_t p = 0; p < plate.size(); ++p) {
      assets << fmt::format("    <mesh name=\"{}_plate{}\" vertex=\"{}\"/>\n", kit_key(int(k)), p, Vertices(plate[p]));
      bodies << fmt::format("      <geom type=\"mesh\" mesh=\"{}_plate{}\" rgba=\"{}\"/>\n", kit_key(int(k)), p, Rgba(kit.plate_gray));
    }
    bodies << "    </body>\n";
    decal_pieces[k].resize(kit.objects.size());
    for (size_t o = 0; o < kit.objects.size(); ++o) {
      const kits::ObjectModel& obj = kit.objects[o];
      for (size_t p = 0; p < obj.pieces.size(); ++p)
        assets << fmt::format("    <mesh name=\"{}_o{}_p{}\" vertex=\"{}\"/>\n", kit_key(int(k)), o, p, Vertices(obj.pieces[p]));
      for (size_t m = 0; m < obj.markings.size(); ++m) {
        size_t piece = 0;
        for (const g::Ring& ring : g::ConvexDecomposition(g::PolygonSet{obj.markings[m].outline})) {
          std::vector<Eigen::Vector3d> pts;
          for (const auto& v : ring) {
            pts.emplace_back(v.x(), v.y(), obj.height - kDecalDepth);
            pts.emplace_back(v.x(), v.y(), obj.height + kDecalLift);
          }
          assets << fmt::format("    <mesh name=\"{}_o{}_m{}_{}\" vertex=\"{}\"/>\n", kit_key(int(k)), o, m, piece++, Vertices(pts));
        }
        decal_pieces[k][o].push_back(piece);
      }
    }
  }
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& so = scene.objects[i];
    const kits::KitModel& kit = scene.kits[so.kit];
    const int o = kit.slots[so.slot].object;
    const kits::ObjectModel& obj = kit.objects[o];
    bodies << fmt::format("    <body name=\"obj{}\" pos=\"{:.6f} {:.6f} {:.6f}\" quat=\"{}\">\n      <freejoint/>\n", i, so.X_WO.x,
                          so.X_WO.y, so.z, Quat(so.X_WO.yaw));
    for (size_t p = 0; p < obj.pieces.size(); ++p)
      bodies << fmt::format("      <geom type=\"mesh\" mesh=\"{}_o{}_p{}\" density=\"{:.1f}\" rgba=\"{}\"/>\n", kit_key(so.kit), o, p,
                            obj.density, Rgba(obj.gray));
    for (size_t m = 0; m < obj.markings.size(); ++m) {
      for (size_t piece = 0; piece < decal_pieces[so.kit][o][m]; ++piece)
        bodies << fmt::format(
            "      <geom type=\"mesh\" mesh=\"{}_o{}_m{}_{}\" group=\"{}\" contype=\"0\" conaffinity=\"0\" density=\"0\" rgba=\"{}\"/>\n",
            kit_key(so.kit), o, m, piece, kDecalGroup, Rgba(obj.markings[m].gray));
    }
    bodies << "    </body>\n";
  }
  // Constraint buffers: MuJoCo 2.2 allocates njmax^2 numbers (140 ms to load at njmax 2000, 9 ms
  // at 500), so size them to the scene: per object 8 plus up to 6 contacts per collision piece, at
  // least 32 (a round object of few pieces dropped onto others or across the plate's convex
  // pieces touches many at once: fruits overflowed 174 in the soak, bench/soak.py), plus room for
  // the kits' walls; 3 rows per elliptic-cone contact.
  int ncon = 100;
  for (const auto& so : scene.objects)
    ncon += std::max(32, 8 + 6 * int(scene.kits[so.kit].objects[scene.kits[so.kit].slots[so.slot].object].pieces.size()));
  const int njmax = 3 * ncon;
  return fmt::format(R"(<mujoco model="form2fit-cell">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="{:.6f}" gravity="0 0 -9.81" solver="Newton" iterations="40" tolerance="1e-8" cone="elliptic">
    <flag multiccd="enable"/>
  </option>
  <size nconmax="{}" njmax="{}"/>
  <default>
    <geom friction="{:.3f} 0.005 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001" condim="3" margin="0.0002"/>
  </default>
  <asset>
{}  </asset>
  <worldbody>
    <geom name="table" type="box" pos="0 0 -0.025" size="0.6 0.45 0.025" rgba="{}"/>
    <geom name="floor" type="plane" pos="0 0 -{:.3f}" size="5 5 0.1" rgba="0 0 0 0"/>
{}  </worldbody>
</mujoco>
)",
                     options.timestep, ncon, njmax, options.friction, assets.str(), Rgba(options.table_gray), kFloorDepth, bodies.str());
}

namespace {
/// MuJoCo prints warnings on stdout by default, which would corrupt --json output: send them to
/// stderr instead. They are also counted in mjData::warning (World::WarningCount).
void WarnOnStderr(const char* msg) { std::fprintf(stderr, "mujoco: warning: %s\n", msg); }
}  // namespace

World::World(Scene scene, const PhysicsOptions& options) : scene_(std::move(scene)), options_(options) {
  mju_user_warning = WarnOnStderr;
  if (scene_.X_WK.size() != scene_.kits.size()) throw InputError("scene: one kit pose per kit required");
  mjcf_ = BuildMjcf(scene_, options_);
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "form2fit_cell.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, int(mjcf_.size())) != 0) throw InputError("scene: MuJoCo VFS is full");
  const int idx = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[idx], mjcf_.data(), mjcf_.size());
  char error[1000] = "";
  mjModel* m = mj_loadXML(name, vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (!m) throw InputError(fmt::format("scene: MuJoCo could not compile the cell: {}", error));
  model_.reset(m);
  data_.reset(mj_makeData(m));
  body_object_.assign(m->nbody, -1);
  for (int i = 0; i < num_objects(); ++i) {
    const int b = mj_name2id(m, mjOBJ_BODY, fmt::format("obj{}", i).c_str());
    F2F_CHECK(b >= 0, "every scene object has a body");
    object_body_.push_back(b);
    body_object_[b] = i;
  }
  mj_forward(model_.get(), data_.get());
}

World::~World() = default;

void World::ModelDeleter::operator()(mjModel* m) const { mj_deleteModel(m); }
void World::DataDeleter::operator()(mjData* d) const { mj_deleteData(d); }

const kits::ObjectModel& World::object_type(int i) const {
  const SceneObject& o = scene_.objects.at(i);
  return scene_.kits[o.kit].objects[scene_.kits[o.kit].slots[o.slot].object];
}

std::string World::object_type_key(int i) const {
  const SceneObject& o = scene_.objects.at(i);
  return scene_.kits[o.kit].name + "/" + object_type(i).name;
}

g::RigidTransform World::ObjectPose(int i) const {
  const int b = object_body_.at(i);
  const mjtNum* p = data_->xpos + 3 * b;
  const mjtNum* q = data_->xquat + 4 * b;
  g::RigidTransform X = g::RigidTransform::Identity();
  X.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return X;
}

void World::SetObjectPose(int i, const g::RigidTransform& X_WO) {
  const int b = object_body_.at(i);
  const int j = model_->body_jntadr[b];
  mjtNum* qpos = data_->qpos + model_->jnt_qposadr[j];
  mjtNum* qvel = data_->qvel + model_->jnt_dofadr[j];
  const Eigen::Quaterniond q(X_WO.rotation());
  qpos[0] = X_WO.translation().x();
  qpos[1] = X_WO.translation().y();
  qpos[2] = X_WO.translation().z();
  qpos[3] = q.w();
  qpos[4] = q.x();
  qpos[5] = q.y();
  qpos[6] = q.z();
  for (int k = 0; k < 6; ++k) qvel[k] = 0;
  mj_forward(model_.get(), data_.get());
}

std::pair<double, double> World::ObjectSpeed(int i) const {
  const int b = object_body_.at(i);
  const mjtNum* v = data_->qvel + model_->jnt_dofadr[model_->body_jntadr[b]];
  return {std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5])};
}

int World::ObjectOfBody(int body) const { return body >= 0 && body < int(body_object_.size()) ? body_object_[body] : -1; }

double World::Penetration(int i) const {
  const int b = object_body_.at(i);
  double deepest = 0;
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    if (model_->geom_bodyid[con.geom1] != b && model_->geom_bodyid[con.geom2] != b) continue;
    deepest = std::max(deepest, -con.dist);
  }
  return deepest;
}

void World::Step(int n) {
  for (int k = 0; k < n; ++k) mj_step(model_.get(), data_.get());
}

double World::Settle() {
  const int max_steps = int(options_.max_settle_time / options_.timestep);
  constexpr int kQuietSteps = 10;  // consecutive slow steps that count as "at rest"
  int quiet = 0, steps = 0;
  for (; steps < max_steps && quiet < kQuietSteps; ++steps) {
    mj_step(model_.get(), data_.get());
    bool moving = false;
    for (int i = 0; i < num_objects() && !moving; ++i) {
      auto [v, w] = ObjectSpeed(i);
      moving = v > options_.rest_speed || w > options_.rest_spin;
    }
    quiet = moving ? 0 : quiet + 1;
  }
  return steps * options_.timestep;
}

std::optional<World::RayHit> World::CastDown(const g::Point2& xy, double from_z, int exclude_body) const {
  const mjtNum pnt[3] = {xy.x(), xy.y(), from_z};
  const mjtNum vec[3] = {0, 0, -1};
  int geom = -1;
  const mjtNum dist = mj_ray(model_.get(), data_.get(), pnt, vec, nullptr, 1, exclude_body, &geom);
  if (geom < 0 || dist < 0) return std::nullopt;
  RayHit hit;
  hit.z = from_z - dist;
  hit.geom = geom;
  hit.body = model_->geom_bodyid[geom];
  hit.object = ObjectOfBody(hit.body);
  return hit;
}

int World::WarningCount() const {
  int n = 0;
  for (int w = 0; w < mjNWARNING; ++w) n += data_->warning[w].number;
  return n;
}

}  // namespace form2fit::sim
