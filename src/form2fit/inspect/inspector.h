#pragma once
/// `form2fit inspect`'s state and its JSON API, without HTTP (server.h serves it; docs/INSPECT.md
/// documents every route): scenes (a heightmap with what the networks made of it, kept), plans of
/// both planners, the descriptor distances of one object pixel at every turn, a collected
/// dataset's steps and an evaluation run's trials.
///
/// A scene is named by where its heightmap comes from:
///   "heightmap"          the folder of --heightmap (heightmap_gray.png, heightmap_depth.png, ...)
///   "sim:SEED"           the simulated cell with --kit, episode 0 of seed SEED (a new scene per seed)
///   "data:SEQ:STEP"      a dataset step's after heightmap (the kit emptied: what assembly starts from)
///   "eval:TRIAL:STEP"    the heightmap an `eval success --out` run saw at that step

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

namespace form2fit::inspect {

/// What the inspector was started on; every part is optional.
struct Sources {
  std::filesystem::path model, data, eval, heightmap;
  std::string kit;     ///< with the simulated cell: kit name or file (comma list: several kits).
  uint64_t seed = 0;   ///< the first simulated scene's seed.
  std::string sensor = "structured-light";
  std::string device = "cpu";
};

/// One answer: status, content type and body.
struct Reply {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
};

/// Query parameters (decoded).
using Params = std::map<std::string, std::string>;

class Inspector {
 public:
  /// Checks every given folder and file and loads the model.
  /// @throws InputError naming the flag ("--data: DIR: no manifest.json ...").
  explicit Inspector(Sources sources);
  ~Inspector();
  Inspector(const Inspector&) = delete;
  Inspector& operator=(const Inspector&) = delete;

  /// Answers GET /api/`route` ("status", "plan", "map.png", ...). Never throws: a bad parameter is
  /// 400, a missing scene, step or file 404, anything else 500, each with {"error": "..."} (a
  /// missing or corrupt file's message names the file). Safe to call from several threads.
  Reply Api(const std::string& route, const Params& params);
  /// GET /files/`root`/`relative`: a file under one of the given folders ("model", "data", "eval",
  /// "heightmap"), through ResolveUnder (safe_path.h); 403 when refused, 404 when absent.
  Reply File(const std::string& root, const std::string& relative) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace form2fit::inspect
