// Speed of the simulated cell (issue: "one camera frame + heightmap in at most 50 ms; one
// pick-and-place primitive including settling in at most 150 ms", on one core).
// Run: build/form2fit_bench --benchmark_filter=Cell

#include <memory>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "form2fit/perception/heightmap.h"
#include "form2fit/sim/policies.h"
#include "form2fit/sim/scene.h"
#include "form2fit/sim/sim_camera.h"
#include "form2fit/sim/suction_tool.h"

namespace form2fit::sim {
namespace {

const char* const kKits[] = {"tape-runner", "black-floss", "fruits", "deodorants", "zoo-animals"};

std::unique_ptr<World> MakeWorld(const std::string& kit, bool seated) {
  Rng rng = MakeRng(1);
  SceneOptions opt;
  opt.objects_seated = seated;
  opt.random_kit_pose = false;
  auto world = std::make_unique<World>(SampleScene(kits::LoadKits(kit), geometry::Workspace(), opt, rng));
  world->Settle();
  return world;
}

const char* const kSensors[] = {"ideal", "structured-light", "stereo"};

// Arguments: kit index, sensor index (kSensors).
void BM_CellCameraFrameAndHeightmap(benchmark::State& state) {
  cv::setNumThreads(1);
  auto world = MakeWorld(kKits[state.range(0)], true);
  SimCameraOptions options;
  options.sensor = perception::NamedSensorProfile(kSensors[state.range(1)]);
  SimCamera camera(*world, options);
  const geometry::Workspace ws;
  for (auto _ : state) {
    const perception::Heightmap hm = perception::ComputeHeightmap(camera.Capture(), ws);
    benchmark::DoNotOptimize(hm.height.data);
  }
  state.SetLabel(std::string(kKits[state.range(0)]) + ", " + kSensors[state.range(1)]);
}
BENCHMARK(BM_CellCameraFrameAndHeightmap)->ArgsProduct({benchmark::CreateDenseRange(0, 4, 1), {0, 1, 2}})->Unit(benchmark::kMillisecond);

// The error model alone (perception::ApplySensorErrors) on one ideal frame, copied into reused
// buffers each iteration (the copy, about 3 MB, is included). Arguments as above.
void BM_CellSensorErrorsOnly(benchmark::State& state) {
  cv::setNumThreads(1);
  auto world = MakeWorld(kKits[state.range(0)], true);
  SimCamera camera(*world);
  const perception::RgbdFrame ideal = camera.Capture();
  const perception::SensorProfile profile = perception::NamedSensorProfile(kSensors[state.range(1)]);
  perception::RgbdFrame frame = ideal;
  frame.depth = ideal.depth.clone();
  frame.intensity = ideal.intensity.clone();
  Rng rng = MakeRng(2);
  for (auto _ : state) {
    ideal.depth.copyTo(frame.depth);
    ideal.intensity.copyTo(frame.intensity);
    perception::ApplySensorErrors(profile, frame, rng);
    benchmark::DoNotOptimize(frame.depth.data);
  }
  state.SetLabel(std::string(kKits[state.range(0)]) + ", " + kSensors[state.range(1)]);
}
BENCHMARK(BM_CellSensorErrorsOnly)->ArgsProduct({benchmark::CreateDenseRange(0, 4, 1), {0, 1, 2}})->Unit(benchmark::kMillisecond);

// The heightmap alone, from one captured frame: how much of a frame's cost under a sensor profile
// is the heightmap's (its hole fill) rather than the error model's. Arguments as above.
// One frame of the seated kit state.range(0) under sensor state.range(1), for the benchmarks of
// what is computed from a frame.
perception::RgbdFrame CapturedFrame(const benchmark::State& state) {
  auto world = MakeWorld(kKits[state.range(0)], true);
  SimCameraOptions options;
  options.sensor = perception::NamedSensorProfile(kSensors[state.range(1)]);
  return SimCamera(*world, options).Capture();
}

void BM_CellHeightmapOnly(benchmark::State& state) {
  cv::setNumThreads(1);
  const perception::RgbdFrame frame = CapturedFrame(state);
  const geometry::Workspace ws;
  for (auto _ : state) benchmark::DoNotOptimize(perception::ComputeHeightmap(frame, ws).height.data);
  state.SetLabel(std::string(kKits[state.range(0)]) + ", " + kSensors[state.range(1)]);
}
BENCHMARK(BM_CellHeightmapOnly)->ArgsProduct({benchmark::CreateDenseRange(0, 4, 1), {0, 1, 2}})->Unit(benchmark::kMillisecond);

// The flying-pixel filter alone (ComputeHeightmap's first pass) on one frame of each sensor.
void BM_CellFlyingPixelsOnly(benchmark::State& state) {
  cv::setNumThreads(1);
  const perception::RgbdFrame frame = CapturedFrame(state);
  const perception::HeightmapOptions o;
  for (auto _ : state) benchmark::DoNotOptimize(perception::FlyingPixels(frame.depth, o.flying_pixel_step, o.flying_pixel_tolerance).data);
  state.SetLabel(std::string(kKits[state.range(0)]) + ", " + kSensors[state.range(1)]);
}
BENCHMARK(BM_CellFlyingPixelsOnly)->ArgsProduct({benchmark::CreateDenseRange(0, 4, 1), {0, 1, 2}})->Unit(benchmark::kMillisecond);

void BM_CellRenderOnly(benchmark::State& state) {
  auto world = MakeWorld(kKits[state.range(0)], true);
  SimCamera camera(*world);
  for (auto _ : state) benchmark::DoNotOptimize(camera.Capture().depth.data);
  state.SetLabel(kKits[state.range(0)]);
}
BENCHMARK(BM_CellRenderOnly)->DenseRange(0, 4)->Unit(benchmark::kMillisecond);

// Disassembly and its rewind, as the collector will run them: every object is picked from its
// slot (upper layers first) and placed at a random pose in the object half, then each is put back
// in reverse order. Each iteration is one primitive including settling.
void BM_CellPickAndPlace(benchmark::State& state) {
  auto owned = MakeWorld(kKits[state.range(0)], true);
  World& world = *owned;
  SuctionTool tool(world);
  Rng rng = MakeRng(2);
  std::vector<int> order(world.num_objects());
  for (int i = 0; i < world.num_objects(); ++i) order[i] = i;
  const kits::KitModel& kit = world.scene().kits[0];
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return kit.slots[world.scene().objects[a].slot].layer > kit.slots[world.scene().objects[b].slot].layer;
  });
  const int n = world.num_objects();
  int step = 0, sealed = 0, count = 0;
  geometry::PolygonSet placed;
  for (auto _ : state) {
    const bool out = step < n;
    const int object = out ? order[step] : order[2 * n - 1 - step];
    robot::PickPlaceAction a;
    if (out) {
      // A random free pose in the object half, as the collector samples it.
      if (step == 0) placed.clear();
      const kits::ObjectModel& type = world.object_type(object);
      const geometry::Pose2 X_WO = {world.ObjectPose(object).translation().x(), world.ObjectPose(object).translation().y(),
                                    geometry::YawOf(world.ObjectPose(object))};
      geometry::Pose2 X_new;
      SampleFreePose(type.footprint, placed, world.scene().workspace.object_half(), M_PI, 0.01, 2000, rng, &X_new);
      placed = geometry::Union(placed, geometry::Transformed(type.footprint, X_new));
      a.p_W = world.ObjectPose(object) * type.suction_point_O;
      a.theta = geometry::WrapAngle(X_new.yaw - X_WO.yaw);
      const geometry::Point2 q = X_new * geometry::Point2(type.suction_point_O.x(), type.suction_point_O.y());
      a.q_W = Eigen::Vector3d(q.x(), q.y(), 0);
    } else {
      a = OracleAction(world, object, world.scene().objects[object].kit, world.scene().objects[object].slot);
    }
    sealed += tool.Execute(a).suction_sealed;
    ++count;
    step = (step + 1) % (2 * n);
  }
  state.counters["sealed"] = double(sealed) / std::max(1, count);
  state.SetLabel(kKits[state.range(0)]);
}
BENCHMARK(BM_CellPickAndPlace)->DenseRange(0, 4)->Unit(benchmark::kMillisecond);

void BM_CellBuildWorld(benchmark::State& state) {
  const auto kits = kits::LoadKits(kKits[state.range(0)]);
  for (auto _ : state) {
    Rng rng = MakeRng(1);
    SceneOptions opt;
    opt.objects_seated = true;
    World world(SampleScene(kits, geometry::Workspace(), opt, rng));
    benchmark::DoNotOptimize(world.data());
  }
  state.SetLabel(kKits[state.range(0)]);
}
BENCHMARK(BM_CellBuildWorld)->DenseRange(0, 4)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace form2fit::sim
