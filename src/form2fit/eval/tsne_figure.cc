#include "form2fit/eval/tsne_figure.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"
#include "form2fit/common/random.h"
#include "form2fit/common/version.h"
#include "form2fit/sim/object_alone.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/perception/heightmap.h"
#include "form2fit/perception/image_io.h"

namespace form2fit::eval {
namespace {
namespace fs = std::filesystem;

struct Panel {
  std::string kit, object;
  int turn = 0;
  double yaw_deg = 0;
  cv::Mat gray;                        ///< network resolution, the object half.
  Eigen::Vector2i centre;              ///< network pixel at the panel's centre.
  std::vector<Eigen::Vector2i> pixels; ///< the object's network pixels.
  size_t first = 0;                    ///< index of its first pixel in the point list.
};

}  // namespace

Json MakeTsneFigure(const nn::Model& model, const std::string& model_dir, const std::vector<kits::KitModel>& kits, const fs::path& out,
                    const TsneFigureOptions& opt) {
  if (!model.Has("matching")) throw InputError(fmt::format("{}: the model has no matching network", model_dir));
  if (opt.rotations < 1) throw InputError(fmt::format("eval tsne: --turns: must be >= 1, got {}", opt.rotations));
  if (opt.max_points < 10) throw InputError(fmt::format("eval tsne: --max-points: must be >= 10, got {}", opt.max_points));
  const geometry::Workspace ws(model.info().workspace);
  const int ds = model.info().network.downsample;
  Rng rng = MakeRng(opt.seed, 0x75E1);
  std::vector<Panel> panels;
  std::vector<std::vector<float>> descriptors;
  for (const auto& kit : kits)
    for (size_t t = 0; t < kit.objects.size(); ++t) {
      const double start = Uniform(rng, -M_PI, M_PI);
      for (int r = 0; r < opt.rotations; ++r) {
        Panel p;
        p.kit = kit.name;
        p.object = kit.objects[t].name;
        p.turn = r;
        const double yaw = start + 2 * M_PI * r / opt.rotations;
        p.yaw_deg = geometry::WrapAngle(yaw) * 180 / M_PI;
        const geometry::Rect2 half = ws.object_half();
        const perception::Heightmap full = sim::RenderObjectAlone(kit, static_cast<int>(t), {half.center().x(), half.center().y(), yaw}, ws, opt.camera);
        const perception::Heightmap obj = perception::ObjectHalf(full, ws);
        const cv::Mat input = nn::NetworkInput(obj, ds);
        cv::Mat channels[2];
        cv::split(input, channels);
        channels[0].convertTo(p.gray, CV_8UC1, 255.0);
        const cv::Mat mask = nn::DownsampleMask(obj.height > sim::kAloneObjectMinHeight, ds);
        const nn::DescriptorMap d = model.ObjectDescriptors(obj);
        Eigen::Vector2d sum = Eigen::Vector2d::Zero();
        p.first = descriptors.size();
        for (int rr = 0; rr < mask.rows; ++rr)
          for (int cc = 0; cc < mask.cols; ++cc)
            if (mask.at<uint8_t>(rr, cc)) {
              p.pixels.emplace_back(rr, cc);
              descriptors.emplace_back(d.at(rr, cc), d.at(rr, cc) + d.dim);
              sum += Eigen::Vector2d(rr, cc);
            }
        if (p.pixels.empty()) throw InputError(fmt::format("eval tsne: {}/{}: the object is not seen on the object half", kit.name, p.object));
        p.centre = (sum / double(p.pixels.size())).array().round().cast<int>();
        panels.push_back(std::move(p));
      }
    }
  const int n = static_cast<int>(descriptors.size()), dim = static_cast<int>(descriptors.front().size());
  // t-SNE on a random subset; every pixel takes the embedding of its nearest subset descriptor.
  Eigen::MatrixXd all(n, dim);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < dim; ++d) all(i, d) = descriptors[i][d];
  const int m = std::min(n, opt.max_points);
  TsneOptions to = opt.tsne;
  to.seed = opt.seed;
  to.perplexity = std::min(to.perplexity, (m - 1) / 3.0);  // what EmbedThroughSubset uses, for tsne.json
  const SubsetEmbedding embedded = EmbedThroughSubset(all, opt.max_points, to, rng);
  const TsneResult& r = embedded.tsne;
  const std::vector<int>& nearest = embedded.nearest;
  const Eigen::MatrixXd colours = ToColours(r.embedding);

  // The picture: one row per object, one column per turn; labels on the left.
  const int side = opt.panel_pixels * opt.zoom, label_w = 170, gap = 4, head = 28;
  const int rows = static_cast<int>(panels.size()) / opt.rotations;
  cv::Mat img(head + rows * (side + gap), label_w + opt.rotations * (side + gap), CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(img, fmt::format("t-SNE of object descriptors ({}), columns: turns of {:.0f} deg", model_dir, 360.0 / opt.rotations),
              cv::Point(6, 19), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  fs::create_directories(out);
  std::ofstream csv(out / "tsne_points.csv.tmp");
  csv << "kit,object,turn,yaw_deg,row,col,e1,e2,e3,r,g,b\n";
  for (size_t k = 0; k < panels.size(); ++k) {
    const Panel& p = panels[k];
    const int row = static_cast<int>(k) / opt.rotations, col = p.turn;
    const cv::Point origin(label_w + col * (side + gap), head + row * (side + gap));
    const int r0 = p.centre.x() - opt.panel_pixels / 2, c0 = p.centre.y() - opt.panel_pixels / 2;
    cv::Mat panel(opt.panel_pixels, opt.panel_pixels, CV_8UC3, cv::Scalar(0, 0, 0));
    for (int rr = 0; rr < opt.panel_pixels; ++rr)
      for (int cc = 0; cc < opt.panel_pixels; ++cc) {
        const int gr = r0 + rr, gc = c0 + cc;
        if (gr < 0 || gc < 0 || gr >= p.gray.rows || gc >= p.gray.cols) continue;
        const uint8_t g = static_cast<uint8_t>(p.gray.at<uint8_t>(gr, gc) / 2);  // dimmed background
        panel.at<cv::Vec3b>(rr, cc) = cv::Vec3b(g, g, g);
      }
    for (size_t i = 0; i < p.pixels.size(); ++i) {
      const int idx = static_cast<int>(p.first + i);
      const Eigen::Vector3d e = colours.row(nearest[idx]).transpose();
      const Eigen::VectorXd y = r.embedding.row(nearest[idx]);
      const int rr = p.pixels[i].x() - r0, cc = p.pixels[i].y() - c0;
      if (rr >= 0 && cc >= 0 && rr < opt.panel_pixels && cc < opt.panel_pixels)
        panel.at<cv::Vec3b>(rr, cc) = cv::Vec3b(uint8_t(std::lround(e.z())), uint8_t(std::lround(e.y())), uint8_t(std::lround(e.x())));
      csv << fmt::format("{},{},{},{:.1f},{},{},{:.4f},{:.4f},{:.4f},{},{},{}\n", p.kit, p.object, p.turn, p.yaw_deg, p.pixels[i].x(),
                         p.pixels[i].y(), y[0], y.size() > 1 ? y[1] : 0.0, y.size() > 2 ? y[2] : 0.0, std::lround(e.x()), std::lround(e.y()),
                         std::lround(e.z()));
    }
    cv::Mat big;
    cv::resize(panel, big, cv::Size(side, side), 0, 0, cv::INTER_NEAREST);
    big.copyTo(img(cv::Rect(origin, big.size())));
    if (col == 0)
      cv::putText(img, fmt::format("{}/{}", p.kit, p.object), cv::Point(6, origin.y + side / 2), cv::FONT_HERSHEY_SIMPLEX, 0.42,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, fmt::format("{:.0f} deg", p.yaw_deg), origin + cv::Point(4, 14), cv::FONT_HERSHEY_SIMPLEX, 0.38,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  csv.close();
  if (!csv) throw InputError(fmt::format("{}: could not be written", (out / "tsne_points.csv").string()));
  fs::rename(out / "tsne_points.csv.tmp", out / "tsne_points.csv");
  perception::WritePngFile(out / "tsne.png", img);
  Json kit_names = Json::array();
  for (const auto& k : kits) kit_names.push_back(k.name);
  Json j = {{"model", model_dir},
            {"kits", kit_names},
            {"objects", rows},
            {"turns", opt.rotations},
            {"points", n},
            {"embedded_points", m},
            {"kl_divergence", r.kl_divergence},
            {"config", {{"perplexity", to.perplexity}, {"iterations", to.iterations}, {"seed", opt.seed}, {"max_points", opt.max_points}}},
            {"files", {(out / "tsne.png").string(), (out / "tsne_points.csv").string()}},
            {"commit", BuildCommit()}};
  WriteJsonFile(out / "tsne.json", j);
  return j;
}

}  // namespace form2fit::eval
