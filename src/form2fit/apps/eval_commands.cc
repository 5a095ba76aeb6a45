#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/apps/planner_flags.h"
#include "form2fit/apps/workspace_flags.h"
#include "form2fit/perception/sensor_profile.h"
#include "form2fit/common/error.h"
#include "form2fit/common/progress.h"
#include "form2fit/common/version.h"
#include "form2fit/eval/runner.h"
#include "form2fit/eval/paper_figures.h"
#include "form2fit/eval/pose_benchmark.h"
#include "form2fit/eval/tsne_figure.h"
#include "form2fit/common/strings.h"
#include "form2fit/nn/model.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/image_io.h"
#include "form2fit/planning/planner.h"
#include "form2fit/kits/kit_model.h"

namespace form2fit::apps {
namespace {

struct EvalFlags {
  std::string model, kit, heightmap, out, pictures, sensor = "structured-light", device = "cpu";
  int trials = 40, trials_per_pose = 8, attempts = 2, sequences = 25, workers = 2, turns = 4, max_points = 2000;
  double kit_yaw_deg = 120;
  uint64_t seed = eval::kFirstTestSeed, tsne_seed = 0, test_seed = eval::kFirstTestSeed;
  bool novel = false, json = false, no_intervene = false, add_shape_fit = true, no_observations = false;
  std::vector<double> pick;  // plan --pick ROW,COL
  PlannerFlags plan_flags, success_flags, add_flags;
  WorkspaceFlags grid;  // on plan and eval success (one of them runs)
};

void PlanCommand(const EvalFlags& f) {
  const nn::Model model = nn::Model::Load(f.model, f.device);
  const geometry::Workspace ws(f.grid.ForModel(model.info(), f.model));
  const perception::Heightmap hm = perception::ReadHeightmap(f.heightmap, "heightmap");
  if (hm.rows() != ws.rows() || hm.cols() != ws.cols())
    throw InputError(fmt::format("{}/heightmap_gray.png: is {}x{}, the model's grid is {}", f.heightmap, hm.rows(), hm.cols(),
                                 geometry::DescribeGrid(ws.config())));
  planning::PlannerOptions po = f.plan_flags.Options();
  if (!f.pick.empty()) {
    const cv::Mat only = planning::PickMaskAt({f.pick[0], f.pick[1]}, ws, model.info().network.downsample);
    po.pick_mask = po.pick_mask.empty() ? only : (po.pick_mask & only);
  }
  const planning::Plan plan = planning::PlanStep(model, hm, ws, po);
  Json j = plan.ToJson();
  j["model"] = f.model;
  j["heightmap"] = f.heightmap;
  j["planner"] = eval::PlannerName(po);
  if (!f.out.empty()) {
    const int ds = model.info().network.downsample;
    std::filesystem::create_directories(f.out);
    perception::WritePngFile(std::filesystem::path(f.out) / "plan.png", planning::DrawPlan(plan, hm, ws, ds));
    perception::WritePngFile(std::filesystem::path(f.out) / "maps.png", planning::DrawMaps(plan, ws));
    j["pictures"] = {(std::filesystem::path(f.out) / "plan.png").string(), (std::filesystem::path(f.out) / "maps.png").string()};
  }
  if (f.json) {
    std::cout << j.dump(2) << "\n";
  } else if (!plan.valid) {
    fmt::print("no plan: {} pick and {} place candidates\n", plan.picks.size(), plan.places.size());
  } else {
    fmt::print("pick p = ({:.1f}, {:.1f}) mm, place q = ({:.1f}, {:.1f}) mm, turn theta = {:.0f} deg (rotation {}), descriptor distance {:.3f}\n",
               plan.p_W.x() * 1e3, plan.p_W.y() * 1e3, plan.q_W.x() * 1e3, plan.q_W.y() * 1e3, plan.theta * 180 / M_PI, plan.rotation,
               plan.distance);
    if (!f.out.empty()) fmt::print("pictures: {}/plan.png, {}/maps.png\n", f.out, f.out);
  }
  if (!plan.valid) throw InputError(fmt::format("{}: the planner found no candidate", f.heightmap));
}

void SuccessCommand(const EvalFlags& f) {
  const nn::Model model = nn::Model::Load(f.model, f.device);
  const planning::PlannerOptions planner = f.success_flags.Options();
  eval::RunOptions opt;
  opt.workspace = f.grid.ForModel(model.info(), f.model);
  const auto kits = kits::LoadKits(f.kit, geometry::Workspace(opt.workspace));
  opt.trials = f.trials;
  opt.trials_per_kit_pose = f.trials_per_pose;
  opt.seed = f.seed;
  opt.novel = f.novel;
  opt.scene.kit_yaw_range = f.kit_yaw_deg * M_PI / 180;
  opt.actions_per_object = f.attempts;
  opt.intervene = !f.no_intervene;
  opt.camera.sensor = perception::LoadSensorProfile(f.sensor);
  if (!f.out.empty() && !f.no_observations) opt.observations = std::filesystem::path(f.out) / "observations";
  Progress bar("trials", f.trials);
  eval::TrialReport report = eval::RunTrials(kits, eval::Form2FitPolicyFactory(model, planner, f.pictures), opt,
                                             [&](int done, int, double rate) { bar.Update(done, fmt::format("success {:.2f}", rate)); });
  bar.Finish();
  report.model = f.model;
  report.planner = eval::PlannerName(planner);
  report.planner_options = eval::PlannerOptionsJson(planner);
  report.config["network"] = nn::ToJson(model.info().network);
  Json r = report.ToJson();
  const auto paper = eval::PaperSuccess(f.kit, f.novel);
  r["paper_success_rate"] = paper ? Json(*paper) : Json(nullptr);
  if (!f.pictures.empty()) r["pictures"] = f.pictures;
  if (!f.out.empty()) {
    std::filesystem::create_directories(f.out);
    WriteJsonFile(std::filesystem::path(f.out) / "success.json", r);
  }
  if (f.json) {
    std::cout << r.dump(2) << "\n";
    return;
  }
  const Interval ci = report.ci95();
  fmt::print("## eval success: `{}` ({} trials, seed {}{}, sensor {}, planner {}, model `{}`, commit {})\n\n", f.kit, f.trials, f.seed,
             f.seed >= eval::kFirstTestSeed ? " (held out)" : " (development)", opt.camera.sensor.name, report.planner, f.model, report.commit);
  fmt::print("| object | success |\n|---|---|\n");
  for (const auto& [label, s, n] : report.per_object()) fmt::print("| {} | {:.2f} ({}/{}) |\n", label, double(s) / n, s, n);
  fmt::print("| **mean** | **{:.3f}** [{:.3f}, {:.3f}] (paper: {}) |\n\n", report.success_rate(), ci.lo, ci.hi,
             paper ? fmt::format("{:.2f}", *paper) : "-");
  fmt::print("{} placements; suction sealed in {:.2f} of {} actions; {} interventions; {:.2f} s per plan; 95% Wilson interval over placements\n",
             report.placements(), r["suction_rate"].get<double>(), r["actions"].get<int>(), r["interventions"].get<int>(),
             r["plan_seconds_mean"].get<double>());
  if (!f.pictures.empty()) fmt::print("pictures of trial 0: {}/step_NN_plan.png, step_NN_maps.png\n", f.pictures);
}

void AddAucCommand(const EvalFlags& f) {
  const std::vector<kits::KitModel> kits = kits::LoadKits(f.kit);
  std::vector<std::string> models = SplitCommaList(f.model);
  if (models.size() != 1 && models.size() != kits.size())
    throw InputError(fmt::format("--model: give one model or one per kit ({} kits, {} models)", kits.size(), models.size()));
  std::vector<eval::KitUnderTest> under_test;
  for (size_t i = 0; i < kits.size(); ++i) under_test.push_back({kits[i], nn::ResolveModelDir(models[models.size() == 1 ? 0 : i])});
  eval::AddAucOptions opt;
  opt.sequences = f.sequences;
  opt.seed = f.test_seed;
  opt.workers = f.workers;
  opt.out = f.out;
  const planning::PlannerOptions planner = f.add_flags.Options();
  opt.shape_fit = planner.shape_fit && f.add_shape_fit;
  opt.shape = planner.shape;
  opt.camera.sensor = perception::LoadSensorProfile(f.sensor);
  std::unique_ptr<Progress> bar;
  const eval::AddAucResult result = eval::EvalAddAuc(under_test, opt, [&](int done, int total) {
    if (!bar) bar = std::make_unique<Progress>("steps", total);
    bar->Update(done, "");
  });
  if (bar) bar->Finish();
  Json r = result.ToJson();
  r["sensor"] = opt.camera.sensor.name;
  r["planner"] = eval::PlannerName(planner);
  const std::filesystem::path out(f.out);
  WriteJsonFile(out / "add_auc.json", r);
  perception::WritePngFile(out / "add_curves.png", eval::DrawAddCurves(r));
  if (f.json) {
    std::cout << r.dump(2) << "\n";
    return;
  }
  fmt::print("## eval add-auc ({} test sequences per kit, seed {}, sensor {}, commit {})\n\n", f.sequences, f.test_seed, opt.camera.sensor.name,
             result.commit);
  fmt::print("| kit | steps | Form2Fit AUC | ORB-PE AUC | Form2Fit median ADD | ORB-PE median ADD | flips Form2Fit / ORB-PE | paper Form2Fit / ORB-PE |\n"
             "|---|---|---|---|---|---|---|---|\n");
  auto mm = [](const std::optional<double>& v) { return v ? fmt::format("{:.1f} mm", *v) : std::string("-"); };
  for (const eval::KitAddAuc& k : result.kits) {
    const std::string paper = k.paper ? fmt::format("{:.3f} / {:.3f}", k.paper->form2fit, k.paper->orb_pe) : "-";
    fmt::print("| {} | {} | {:.3f} | {:.3f} | {} | {} | {} / {} | {} |\n", k.kit, k.steps, k.form2fit.auc, k.orb_pe.auc, mm(k.form2fit.add_median_mm),
               mm(k.orb_pe.add_median_mm), k.form2fit.flips, k.orb_pe.flips, paper);
  }
  fmt::print("| **mean** | | **{:.3f}** | **{:.3f}** | | | | 0.094 / 0.089 |\n\n", result.mean_form2fit, result.mean_orb_pe);
  if (result.mean_form2fit_shape_fit) {
    fmt::print("Form2Fit finished by the planner's shape fit (not in the paper):");
    for (const eval::KitAddAuc& k : result.kits)
      fmt::print(" {} {:.3f} (median {}, {} flips);", k.kit, k.form2fit_shape_fit->auc, mm(k.form2fit_shape_fit->add_median_mm),
                 k.form2fit_shape_fit->flips);
    fmt::print(" mean {:.3f}\n\n", *result.mean_form2fit_shape_fit);
  }
  fmt::print("AUC up to 10 cm, unnormalised (perfect: 0.100). Written: {}/add_auc.json, {}/add_curves.png, {}/KIT/steps.json\n", f.out, f.out, f.out);
}

void TsneCommand(const EvalFlags& f) {
  const nn::Model model = nn::Model::Load(f.model);
  const std::vector<kits::KitModel> kits = kits::LoadKits(f.kit);
  eval::TsneFigureOptions opt;
  opt.rotations = f.turns;
  opt.max_points = f.max_points;
  opt.seed = f.tsne_seed;
  opt.camera.sensor = perception::LoadSensorProfile(f.sensor);
  const Json r = eval::MakeTsneFigure(model, f.model, kits, f.out, opt);
  if (f.json) {
    std::cout << r.dump(2) << "\n";
    return;
  }
  fmt::print("t-SNE of {} object pixels ({} embedded, KL divergence {:.3f}) of {} objects at {} turns\n", r["points"].get<int>(),
             r["embedded_points"].get<int>(), r["kl_divergence"].get<double>(), r["objects"].get<int>(), f.turns);
  fmt::print("pictures: {}/tsne.png; points: {}/tsne_points.csv; summary: {}/tsne.json\n", f.out, f.out, f.out);
}

}  // namespace

void AddEvalCommands(CLI::App& app) {
  auto f = std::make_shared<EvalFlags>();
  CLI::App* plan = app.add_subcommand("plan", "Plan one assembly step (p, q, theta) on a captured heightmap with a trained model");
  plan->add_option("--model", f->model, "Model directory, or a shipped model's name (fruits, training-kits, ...)")->required();
  plan->add_option("--heightmap", f->heightmap, "Folder with heightmap_gray.png, heightmap_depth.png and heightmap_depth.json (its depth_unit_m; without it, millimetres), as form2fit heightmap or scene render write them")
      ->required();
  f->plan_flags.Add(plan);
  f->grid.Add(plan);
  plan->add_option("--device", f->device, "The networks' device: cpu, or cuda with a CUDA libtorch")->capture_default_str();
  plan->add_option("--pick", f->pick, "Plan with this pick only: full-grid cell ROW,COL on the object half (its network pixel)")
      ->delimiter(',')
      ->expected(2);
  plan->add_option("--out", f->out, "Write plan.png and maps.png here");
  plan->add_flag("--json", f->json, "Print JSON");
  plan->callback([f] { PlanCommand(*f); });

  CLI::App* eval = app.add_subcommand("eval", "The paper's evaluation protocols in the simulated cell");
  eval->require_subcommand(1);
  CLI::App* success = eval->add_subcommand("success", "Assembly success under random kit and object poses (Tables II and III, novel kits)");
  success->add_option("--model", f->model, "Model directory, or a shipped model's name (fruits, training-kits, ...)")->required();
  success->add_option("--kit", f->kit, "Kit name or file; a comma list puts several kits in one scene")->required();
  success->add_option("--trials", f->trials, "Trials (the protocol: 5 kit poses x 8)")->capture_default_str();
  success->add_option("--trials-per-kit-pose", f->trials_per_pose, "Trials that share one random kit pose")->capture_default_str();
  success->add_option("--seed", f->seed, "Random seed (1000 and above: held-out test seeds; below: development)")->capture_default_str();
  success->add_option("--sensor", f->sensor, SensorFlagHelp())->capture_default_str();
  f->success_flags.Add(success);
  f->grid.Add(success);
  success->add_option("--device", f->device, "The networks' device: cpu, or cuda with a CUDA libtorch")->capture_default_str();
  success->add_option("--attempts", f->attempts, "Action budget per object")->capture_default_str();
  success->add_option("--kit-yaw-range", f->kit_yaw_deg, "Kit yaw drawn within +- this (degrees; the paper: 120)")->capture_default_str();
  success->add_flag("--novel", f->novel, "Novel kits: placements equal under the outline's symmetry count");
  success->add_flag("--no-intervene", f->no_intervene, "Do not seat misplaced objects by hand");
  success->add_option("--pictures", f->pictures, "Write the first trial's plans and maps here");
  success->add_option("--out", f->out,
                      "Also write the report (every trial and step) to OUT/success.json and each step's heightmap to OUT/observations/ "
                      "(what form2fit inspect --eval OUT shows)");
  success->add_flag("--no-observations", f->no_observations, "With --out: do not write the steps' heightmaps");
  success->add_flag("--json", f->json, "Print JSON");
  success->callback([f] { SuccessCommand(*f); });

  CLI::App* add = eval->add_subcommand("add-auc", "Pose accuracy (ADD-AUC, Table I): Form2Fit's descriptors against the ORB-PE baseline");
  add->add_option("--model", f->model, "Model directory or a shipped model's name, or a comma list with one model per kit")->required();
  add->add_option("--kit", f->kit, "Kit name or file, or a comma list (the paper: the four training kits)")->required();
  add->add_option("--out", f->out, "Directory for the test sequences (OUT/KIT/data, reused), steps.json, add_auc.json, add_curves.png")
      ->required();
  add->add_option("--sequences", f->sequences, "Test sequences per kit (collected by disassembly)")->capture_default_str();
  add->add_option("--seed", f->test_seed, "Seed of the test collection (1000 and above: held out)")->capture_default_str();
  add->add_option("--workers", f->workers, "Collection workers")->capture_default_str();
  add->add_option("--sensor", f->sensor, SensorFlagHelp())->capture_default_str();
  f->add_flags.Add(add, false);
  add->add_flag("--shape-fit,!--no-shape-fit", f->add_shape_fit,
                "With --planner full: also report the estimate finished by the planner's shape fit (a third method, not in the paper)");
  add->add_flag("--json", f->json, "Print JSON");
  add->callback([f] { AddAucCommand(*f); });

  CLI::App* tsne = eval->add_subcommand("tsne", "Feature visualisation: object descriptors by t-SNE as colours, several kits and turns (PNG)");
  tsne->add_option("--model", f->model, "Model directory, or a shipped model's name (fruits, training-kits, ...)")->required();
  tsne->add_option("--kit", f->kit, "Kit name or file, or a comma list")->required();
  tsne->add_option("--out", f->out, "Directory for tsne.png, tsne_points.csv, tsne.json")->required();
  tsne->add_option("--turns", f->turns, "Turns per object, evenly spaced")->capture_default_str();
  tsne->add_option("--max-points", f->max_points, "Pixels embedded by t-SNE (others take their nearest's colour)")->capture_default_str();
  tsne->add_option("--seed", f->tsne_seed, "Random seed (turns, subset, t-SNE)")->capture_default_str();
  tsne->add_option("--sensor", f->sensor, SensorFlagHelp())->capture_default_str();
  tsne->add_flag("--json", f->json, "Print JSON");
  tsne->callback([f] { TsneCommand(*f); });
}

}  // namespace form2fit::apps
