#include <filesystem>
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/common/error.h"
#include "form2fit/common/strings.h"
#include "form2fit/kits/kit_maker.h"
#include "form2fit/kits/kit_model.h"

namespace form2fit::apps {
namespace {

struct KitsFlags {
  bool json = false;
  std::string kit;
  std::vector<std::string> objects;
  std::string scale = "1,1,1";
  std::string units = "mm";
  std::vector<int> symmetry;
  std::string out;
  double depth_fraction = 0.6;
  std::string up = "z";
  double size_mm = 0;
};

Eigen::Vector3d ParseScale(const std::string& text, double unit) {
  std::vector<double> v;
  for (const std::string& item : SplitCommaList(text)) {
    try {
      size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw InputError(fmt::format("--scale '{}': expected X,Y,Z numbers", text));
    }
  }
  if (v.size() == 1) v = {v[0], v[0], v[0]};
  if (v.size() != 3 || !(v[0] > 0 && v[1] > 0 && v[2] > 0))
    throw InputError(fmt::format("--scale '{}': expected one or three positive numbers", text));
  return Eigen::Vector3d(v[0], v[1], v[2]) * unit;
}

void ListKitsCommand(const KitsFlags& f) {
  Json all = Json::array();
  for (const auto& name : kits::ListKits()) {
    const kits::KitModel kit = kits::LoadKit(kits::ResolveKit(name));
    all.push_back({{"name", kit.name}, {"objects", kit.slots.size()}, {"description", kit.description}});
  }
  if (f.json) {
    std::cout << all.dump(2) << "\n";
    return;
  }
  fmt::print("{:<18} {:>7}  {}\n", "kit", "objects", "description");
  for (const auto& k : all) fmt::print("{:<18} {:>7}  {}\n", k["name"].get<std::string>(), k["objects"].get<int>(), k["description"].get<std::string>());
}

void ShowKitCommand(const KitsFlags& f) {
  const kits::KitModel kit = kits::LoadKit(kits::ResolveKit(f.kit));
  const Json j = kits::KitSummary(kit);
  if (f.json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  fmt::print("{}: {}\n  file: {}\n  plate: {:.0f} x {:.0f} x {:.0f} mm, clearance {:.1f} mm, draft {:.1f} mm\n", kit.name, kit.description,
             kit.path.string(), kit.plate_width * 1e3, kit.plate_depth * 1e3, kit.thickness * 1e3, kit.clearance * 1e3, kit.draft * 1e3);
  fmt::print("  objects:\n");
  for (const auto& o : j["objects"])
    fmt::print("    {:<14} {:>5.0f} x {:>4.0f} x {:>3.0f} mm  symmetry {}  {} collision pieces  ({})\n", o["name"].get<std::string>(),
               o["size_mm"][0].get<double>(), o["size_mm"][1].get<double>(), o["size_mm"][2].get<double>(), o["symmetry"].get<int>(),
               o["collision_pieces"].get<int>(), o["source"].get<std::string>());
  fmt::print("  slots:\n");
  int i = 0;
  for (const auto& s : j["slots"])
    fmt::print("    [{}] {:<14} at ({:>6.1f}, {:>6.1f}) mm, {:>6.1f} deg, depth {:.0f} mm, layer {}{}\n", i++, s["object"].get<std::string>(),
               s["pose"][0].get<double>(), s["pose"][1].get<double>(), s["pose"][2].get<double>(), s["depth_mm"].get<double>(),
               s["layer"].get<int>(), s["train"].get<bool>() ? "" : "  (held out of training)");
}

void MakeKitCommand(const KitsFlags& f) {
  kits::KitMakerOptions opt;
  opt.scale = ParseScale(f.scale, kits::MeshUnitLength(f.units));
  opt.symmetry = f.symmetry;
  opt.up = kits::ParseUpAxis(f.up);
  opt.fit_size = f.size_mm * 1e-3;
  opt.depth_fraction = f.depth_fraction;
  std::vector<std::filesystem::path> meshes(f.objects.begin(), f.objects.end());
  // The kit file names its meshes relative to its folder, which must exist to resolve them.
  const std::filesystem::path out_dir = std::filesystem::path(f.out).parent_path();
  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);
  const Json kit = kits::MakeKit(meshes, f.out, opt);
  WriteJsonFile(f.out, kit);
  const kits::KitModel parsed = kits::LoadKit(f.out);
  fmt::print("wrote {}: {} objects on a {:.0f} x {:.0f} x {:.0f} mm plate\n", f.out, parsed.objects.size(), parsed.plate_width * 1e3,
             parsed.plate_depth * 1e3, parsed.thickness * 1e3);
  for (const auto& o : parsed.objects)
    fmt::print("  {:<16} symmetry {}  {} collision pieces  from {}\n", o.name, o.symmetry, o.pieces.size(), o.source);
}

}  // namespace

void AddKitsCommands(CLI::App& app) {
  auto flags = std::make_shared<KitsFlags>();
  CLI::App* kits = app.add_subcommand("kits", "The kit library: list, show, make kits for your own meshes");
  kits->require_subcommand(1);

  CLI::App* list = kits->add_subcommand("list", "List the kits in the library (kits/ or $FORM2FIT_KITS)");
  list->add_flag("--json", flags->json, "Print JSON");
  list->callback([flags] { ListKitsCommand(*flags); });

  CLI::App* show = kits->add_subcommand("show", "Show one kit: plate, objects, slots");
  show->add_option("KIT", flags->kit, "Library name or path to a kit JSON file")->required();
  show->add_flag("--json", flags->json, "Print JSON");
  show->callback([flags] { ShowKitCommand(*flags); });

  CLI::App* make = kits->add_subcommand("make", "Build a kit (slots, cavities, symmetries) for a set of OBJ/STL meshes");
  make->add_option("--objects", flags->objects, "Mesh files (.obj, .stl), one object each")->required()->expected(1, -1);
  make->add_option("--scale", flags->scale, "Scale X,Y,Z (or one number) applied in --units")->capture_default_str();
  make->add_option("--units", flags->units, "Units of the mesh files: mm, cm, m, in")->capture_default_str();
  make->add_option("--up", flags->up, "Up axis of the mesh files (x, y or z); it becomes +z")->capture_default_str();
  make->add_option("--size-mm", flags->size_mm, "Scale each mesh uniformly so its footprint's longer side is this long (mm)");
  make->add_option("--symmetry", flags->symmetry, "Rotational symmetry order per mesh (0 continuous, 1 none, -1 estimate)");
  make->add_option("--depth-fraction", flags->depth_fraction, "Cavity depth as a fraction of object height")->capture_default_str();
  make->add_option("--out", flags->out, "Output kit JSON file")->required();
  make->callback([flags] { MakeKitCommand(*flags); });
}

}  // namespace form2fit::apps
