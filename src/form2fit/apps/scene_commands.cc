#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/apps/planner_flags.h"
#include "form2fit/apps/workspace_flags.h"
#include "form2fit/perception/sensor_profile.h"
#include "form2fit/common/error.h"
#include "form2fit/common/progress.h"
#include "form2fit/eval/runner.h"
#include "form2fit/sim/scene_snapshot.h"

namespace form2fit::apps {
namespace {

struct SceneFlags {
  std::string kit;
  uint64_t seed = 0;
  std::vector<std::string> kit_poses;
  bool seated = false;
  bool fixed_kit = false;
  std::string out;
  std::string policy = "oracle";
  int trials = 5;
  bool json = false;
  bool novel = false;
  std::string sensor = "structured-light";
  std::string camera;
  double place_noise_mm = 0, place_noise_deg = 0;
  int attempts = 2, trials_per_pose = 1;
  bool no_intervene = false;
  WorkspaceFlags workspace;
};

geometry::Pose2 ParseKitPose(const std::string& text) {
  double v[3];
  char extra;
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &extra) != 3)
    throw InputError(fmt::format("--kit-pose '{}': expected X_MM,Y_MM,YAW_DEG", text));
  return geometry::Pose2{v[0] * 1e-3, v[1] * 1e-3, v[2] * M_PI / 180};
}

void RenderCommand(const SceneFlags& f) {
  const geometry::Workspace ws(f.workspace.Config());
  const std::vector<kits::KitModel> kits = kits::LoadKits(f.kit, ws);
  Rng rng = MakeRng(f.seed);
  sim::SceneOptions opt;
  opt.objects_seated = f.seated;
  opt.random_kit_pose = !f.fixed_kit;
  for (const auto& text : f.kit_poses) opt.kit_poses.push_back(ParseKitPose(text));
  sim::World world(sim::SampleScene(kits, ws, opt, rng));
  const double settled = world.Settle();
  sim::SimCameraOptions cam;
  if (!f.camera.empty()) {
    const Json j = ReadJsonFile(f.camera);
    const JsonField root(j, f.camera, "");
    cam.intrinsics = perception::PinholeCameraFromJson(root);
    cam.X_WC = geometry::RigidTransformFromJson(root.At("X_WC"));
  }
  cam.sensor = perception::LoadSensorProfile(f.sensor);
  sim::SimCamera camera(world, cam, f.seed);
  WriteSceneSnapshot(world, camera, f.out);
  fmt::print("wrote {}: camera frame, heightmap (full, kit half, object half), scene.json, scene.xml\n", f.out);
  fmt::print("  kits: {}  objects: {}  settled in {:.2f} s simulated\n", kits.size(), world.num_objects(), settled);
}

void RunCommand(const SceneFlags& f) {
  eval::RunOptions opt;
  opt.workspace = f.workspace.Config();
  const std::vector<kits::KitModel> kits = kits::LoadKits(f.kit, geometry::Workspace(opt.workspace));
  opt.trials = f.trials;
  opt.trials_per_kit_pose = f.trials_per_pose;
  opt.seed = f.seed;
  opt.scene.random_kit_pose = !f.fixed_kit;
  opt.novel = f.novel;
  opt.actions_per_object = f.attempts;
  opt.intervene = !f.no_intervene;
  opt.camera.sensor = perception::LoadSensorProfile(f.sensor);
  const eval::PolicyFactory policy = eval::ScriptedPolicyFactory(f.policy, f.place_noise_mm * 1e-3, f.place_noise_deg * M_PI / 180);
  Progress progress("trials", f.trials);
  eval::TrialReport report = eval::RunTrials(kits, policy, opt, [&](int done, int, double) { progress.Update(done); });
  progress.Finish();
  report.config["place_noise_mm"] = f.place_noise_mm;
  report.config["place_noise_deg"] = f.place_noise_deg;
  const Json j = report.ToJson(false);
  if (f.json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  const Interval ci = report.ci95();
  fmt::print("{} on {} over {} trials (seed {}, sensor {}): success {:.3f} [{:.3f}, {:.3f}] of {} placements, suction sealed {:.3f} of {} actions, {:.1f} s\n",
             f.policy, f.kit, f.trials, f.seed, opt.camera.sensor.name, report.success_rate(), ci.lo, ci.hi, report.placements(),
             j["suction_rate"].get<double>(), j["actions"].get<int>(), report.seconds);
  for (const auto& [label, s, n] : report.per_object()) fmt::print("  {:<40} {:.2f}\n", label, double(s) / n);
}

}  // namespace

void AddSceneCommands(CLI::App& app) {
  auto f = std::make_shared<SceneFlags>();
  CLI::App* scene = app.add_subcommand("scene", "The simulated kitting cell: render a scene, run a scripted policy");
  scene->require_subcommand(1);

  CLI::App* render = scene->add_subcommand("render", "Lay out a scene, settle it, and write camera images, heightmaps and poses");
  render->add_option("--kit", f->kit, "Kit name or file; a comma list puts several kits in the scene")->required();
  render->add_option("--seed", f->seed, "Random seed for poses and sensor noise")->capture_default_str();
  render->add_option("--kit-pose", f->kit_poses, "Kit pose X_MM,Y_MM,YAW_DEG in the world (once per kit); default random");
  render->add_flag("--seated", f->seated, "Objects start in their slots (default: loose in the object half)");
  render->add_flag("--fixed-kit", f->fixed_kit, "Kits at the fixed collection pose instead of random");
  render->add_option("--camera", f->camera, "camera.json with intrinsics and pose X_WC (the format scene render writes); default overhead")
      ->check(CLI::ExistingFile);
  render->add_option("--sensor", f->sensor, SensorFlagHelp())->capture_default_str();
  f->workspace.Add(render);
  render->add_option("--out", f->out, "Output folder")->required();
  render->callback([f] { RenderCommand(*f); });

  CLI::App* run = scene->add_subcommand("run", "Run a scripted policy (oracle or random) for seeded trials and report success");
  run->add_option("--kit", f->kit, "Kit name or file; a comma list puts several kits in the scene")->required();
  run->add_option("--policy", f->policy, "oracle (ground truth) or random")->capture_default_str();
  run->add_option("--trials", f->trials, "Number of trials (random kit pose and object poses each)")->capture_default_str();
  run->add_option("--seed", f->seed, "Random seed")->capture_default_str();
  run->add_flag("--fixed-kit", f->fixed_kit, "Kits at the fixed collection pose instead of random");
  run->add_option("--trials-per-kit-pose", f->trials_per_pose, "Trials that share one random kit pose")->capture_default_str();
  run->add_option("--attempts", f->attempts, "Action budget per object in each trial")->capture_default_str();
  run->add_option("--sensor", f->sensor, SensorFlagHelp())->capture_default_str();
  f->workspace.Add(run);
  run->add_flag("--no-intervene", f->no_intervene, "Do not seat misplaced objects by hand");
  run->add_option("--place-noise-mm", f->place_noise_mm, "Oracle only: land each object up to this far off its slot centre in x and y")->capture_default_str();
  run->add_option("--place-noise-deg", f->place_noise_deg, "Oracle only: and turned by up to this many degrees")->capture_default_str();
  run->add_flag("--novel", f->novel, "Judge yaw modulo the outline's symmetry (novel kits) instead of the declared one");
  run->add_flag("--json", f->json, "Print the report as JSON on stdout");
  run->callback([f] { RunCommand(*f); });
}

}  // namespace form2fit::apps
