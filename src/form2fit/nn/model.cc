#include "form2fit/nn/model.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "form2fit/common/data_dir.h"
#include "form2fit/common/error.h"
#include <opencv2/imgproc.hpp>

#include "form2fit/common/random.h"
#include "form2fit/common/threads.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/nn/losses.h"
#include "form2fit/nn/networks.h"

namespace form2fit::nn {

namespace fs = std::filesystem;

ModelInfo ReadModelInfo(const fs::path& dir) {
  const fs::path path = dir / "model.json";
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw MissingFileError(fmt::format("{}: no such file (is {} a model directory?)", path.string(), dir.string()));
  ModelInfo info;
  info.json = ReadJsonFile(path);
  const JsonField root(info.json, path.string(), "");
  root.ExpectObject();
  if (root.At("format").String() != "form2fit-model") root.At("format").Fail("is not \"form2fit-model\"");
  if (root.At("version").Integer() != kModelVersion) root.At("version").Fail(fmt::format("is not {}", kModelVersion));
  info.network = NetworkOptionsFromJson(root.At("network"));
  if (root.Has("workspace")) info.workspace = geometry::WorkspaceConfigFromJson(root.At("workspace"));
  info.normalisation = NormalisationFromJson(root.At("normalisation"));
  const JsonField nets = root.At("nets");
  nets.ExpectArray();
  for (size_t i = 0; i < nets.size(); ++i) {
    const std::string n = nets.At(i).String();
    if (n != "suction" && n != "place" && n != "matching") nets.At(i).Fail("is not suction, place or matching");
    info.nets.push_back(n);
  }
  return info;
}

struct Model::Impl {
  ModelInfo info;
  torch::Device device = torch::kCPU;
  std::map<std::string, Fcn> nets;
  std::unique_ptr<torch::optim::Adam> online;  // created by the first UpdateSuction
  int online_updates = 0;

  torch::Tensor Forward(const std::string& name, const torch::Tensor& raw) {
    const auto it = nets.find(name);
    if (it == nets.end()) throw InputError(fmt::format("model: has no {} network (trained: {})", name, fmt::join(info.nets, ", ")));
    torch::NoGradGuard no_grad;
    // In the network's own layout: channels-last keeps each pixel's descriptor together, which
    // is the layout DescriptorMap copies out (a contiguous NCHW copy here and the transpose back
    // cost a fruits plan about 3 ms).
    return it->second(Normalise(raw.to(device), info.normalisation, info.network.channels_last)).to(torch::kCPU);
  }
};

Model::Model(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Model::Model(Model&&) noexcept = default;
Model& Model::operator=(Model&&) noexcept = default;
Model::~Model() = default;

fs::path ResolveModelDir(const fs::path& dir_or_name) {
  std::error_code ec;
  if (fs::is_directory(dir_or_name, ec) || dir_or_name.has_parent_path() || dir_or_name.empty()) return dir_or_name;
  const fs::path shipped = DataDir() / "models" / dir_or_name;
  return fs::is_directory(shipped, ec) ? shipped : dir_or_name;
}

Model Model::Load(const fs::path& given, const std::string& device) {
  const fs::path dir = ResolveModelDir(given);
  auto impl = std::make_unique<Impl>();
  impl->info = ReadModelInfo(dir);
  if (device == "cuda") {
    if (!torch::cuda::is_available()) throw InputError("--device: cuda: this libtorch has no CUDA support or no GPU is visible");
    impl->device = torch::kCUDA;
  } else if (device != "cpu") {
    throw InputError(fmt::format("--device: unknown device \"{}\" (cpu or cuda)", device));
  }
  for (const std::string& name : impl->info.nets) {
    Fcn net = MakeNetwork(name, impl->info.network);
    LoadNetwork(net, dir / (name + ".pt"));
    net->to(impl->device);
    ApplyMemoryFormat(net);
    net->eval();
    impl->nets.emplace(name, net);
  }
  return Model(std::move(impl));
}

const ModelInfo& Model::info() const { return impl_->info; }
bool Model::Has(const std::string& net) const { return impl_->nets.count(net) > 0; }

namespace {

cv::Mat LogitsToMat(const torch::Tensor& any_layout) {
  const torch::Tensor logits = any_layout.contiguous();  // one channel: already so in either layout
  const int h = static_cast<int>(logits.size(2)), w = static_cast<int>(logits.size(3));
  cv::Mat out(h, w, CV_32FC1);
  std::memcpy(out.ptr<float>(), logits.data_ptr<float>(), sizeof(float) * h * w);
  return out;
}

DescriptorMap ToDescriptorMap(const torch::Tensor& desc_one) {  // [d, H, W]
  const torch::Tensor hwd = desc_one.permute({1, 2, 0}).contiguous();
  DescriptorMap m;
  m.rows = static_cast<int>(hwd.size(0));
  m.cols = static_cast<int>(hwd.size(1));
  m.dim = static_cast<int>(hwd.size(2));
  m.data.assign(hwd.data_ptr<float>(), hwd.data_ptr<float>() + hwd.numel());
  return m;
}

}  // namespace

cv::Mat Model::SuctionLogits(const perception::Heightmap& half) const {
  return LogitsToMat(impl_->Forward("suction", InputTensor({NetworkInput(half, impl_->info.network.downsample)})));
}

cv::Mat Model::PlaceLogits(const perception::Heightmap& kit_half) const {
  return LogitsToMat(impl_->Forward("place", InputTensor({NetworkInput(kit_half, impl_->info.network.downsample)})));
}

DescriptorMap Model::ObjectDescriptors(const perception::Heightmap& object_half) const {
  const NetworkOptions& o = impl_->info.network;
  return ToDescriptorMap(impl_->Forward("matching", InputTensor({NetworkInput(object_half, o.fine_input ? 1 : o.downsample)}))[0]);
}

KitDescriptorSet Model::KitDescriptors(const perception::Heightmap& kit_half) const {
  const int R = impl_->info.network.rotations;
  std::vector<double> angles(R);
  for (int k = 0; k < R; ++k) angles[k] = RotationAngle(k, R);
  const NetworkOptions& o = impl_->info.network;
  const cv::Mat input = NetworkInput(kit_half, o.downsample);
  KitDescriptorSet out;
  out.window = FindKitWindow(input);
  // With fine inputs the same window on the heightmap's cells, turned there.
  const cv::Mat window = KitWindowImage(input, o.fine_input ? NetworkInput(kit_half, 1) : cv::Mat(), out.window, o.downsample);
  const torch::Tensor desc = impl_->Forward("matching", RotateImages(InputTensor(std::vector<cv::Mat>(R, window)), angles));
  for (int k = 0; k < R; ++k) out.rotations.push_back(ToDescriptorMap(desc[k]));
  return out;
}

}  // namespace form2fit::nn

namespace form2fit::nn {

double Model::UpdateSuction(const perception::Heightmap& kit_half, const std::vector<Eigen::Vector2d>& positives,
                            const std::vector<Eigen::Vector2d>& negatives, double learning_rate, double table_height, uint64_t seed) {
  Impl& m = *impl_;
  if (!Has("suction")) throw InputError("model: has no suction network to update");
  Fcn& net = m.nets.at("suction");
  if (!m.online) m.online = std::make_unique<torch::optim::Adam>(net->parameters(), torch::optim::AdamOptions(learning_rate));
  const int ds = m.info.network.downsample;
  MapSample s;
  s.input = NetworkInput(kit_half, ds);
  s.positives = positives;
  s.negatives = negatives;
  // Random negatives only where the heightmap shows nothing above the table.
  cv::Mat raised;
  cv::compare(kit_half.height, table_height, raised, cv::CMP_GT);
  const cv::Mat exclude = DownsampleMask(raised, ds);
  Rng rng = MakeRng(seed, static_cast<uint64_t>(m.online_updates));
  PixelLabels labels;
  MapPixelLabels(s, 0, s.input.rows, s.input.cols, ds, LossOptions{}, exclude, rng, labels);
  net->train();
  const torch::Tensor loss = PixelBceLoss(net(Normalise(InputTensor({s.input}).to(m.device), m.info.normalisation, m.info.network.channels_last)), labels);
  m.online->zero_grad();
  loss.backward();
  m.online->step();
  net->eval();
  ++m.online_updates;
  return loss.item<double>();
}

int SetThreads(int threads) {
  torch::set_num_threads(threads > 0 ? threads : InferenceThreads());
  return torch::get_num_threads();
}

void Model::Save(const fs::path& dir) const {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create directory: {}", dir.string(), ec.message()));
  for (auto& [name, net] : impl_->nets) {
    Fcn copy = net;
    SaveNetwork(copy, dir / (name + ".pt"));
  }
  Json j = impl_->info.json;
  j["online_updates"] = j.value("online_updates", 0) + impl_->online_updates;
  WriteJsonFile(dir / "model.json", j);
}

Json CompareModels(const fs::path& a_dir, const fs::path& b_dir) {
  const fs::path a_path = ResolveModelDir(a_dir), b_path = ResolveModelDir(b_dir);
  const ModelInfo a = ReadModelInfo(a_path), b = ReadModelInfo(b_path);
  if (ToJson(a.network) != ToJson(b.network))
    throw InputError(fmt::format("{}/model.json: network: differs from {}'s (profile and sizes): nothing to compare", b_path.string(), a_path.string()));
  Json out = {{"a", a_path.string()}, {"b", b_path.string()}, {"nets", Json::object()}, {"only_in", Json::array()}};
  for (const std::string& name : a.nets) {
    if (std::find(b.nets.begin(), b.nets.end(), name) == b.nets.end()) {
      out["only_in"].push_back(fmt::format("{}: {}", a_path.string(), name));
      continue;
    }
    Fcn na = MakeNetwork(name, a.network), nb = MakeNetwork(name, b.network);
    LoadNetwork(na, a_path / (name + ".pt"));
    LoadNetwork(nb, b_path / (name + ".pt"));
    torch::NoGradGuard no_grad;
    double diff_sq = 0, norm_sq = 0, max_abs = 0, buffers_max_rel = 0;
    int64_t differing = 0, values = 0;
    const auto pa = na->named_parameters(), pb = nb->named_parameters();
    for (const auto& item : pa) {
      const torch::Tensor x = item.value().to(torch::kFloat64), y = pb[item.key()].to(torch::kFloat64);
      const torch::Tensor d = (x - y).abs();
      diff_sq += d.pow(2).sum().item<double>();
      norm_sq += x.pow(2).sum().item<double>();
      max_abs = std::max(max_abs, d.max().item<double>());
      differing += (d > 1e-5 * torch::max(torch::max(x.abs(), y.abs()), torch::full_like(x, 1e-3))).sum().item<int64_t>();
      values += x.numel();
    }
    const auto ba = na->named_buffers(), bb = nb->named_buffers();
    for (const auto& item : ba) {
      if (!item.value().is_floating_point()) continue;
      const torch::Tensor x = item.value().to(torch::kFloat64), y = bb[item.key()].to(torch::kFloat64);
      buffers_max_rel = std::max(buffers_max_rel, ((x - y).abs().max() / x.abs().max().clamp_min(1e-12)).item<double>());
    }
    out["nets"][name] = {{"relative_l2", std::sqrt(diff_sq / std::max(1e-300, norm_sq))},
                         {"max_abs", max_abs},
                         {"share_differing", static_cast<double>(differing) / std::max<int64_t>(1, values)},
                         {"buffers_max_rel", buffers_max_rel}};
  }
  for (const std::string& name : b.nets)
    if (std::find(a.nets.begin(), a.nets.end(), name) == a.nets.end()) out["only_in"].push_back(fmt::format("{}: {}", b_path.string(), name));
  return out;
}

}  // namespace form2fit::nn
