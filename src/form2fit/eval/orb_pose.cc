#include "form2fit/eval/orb_pose.h"

#include <fmt/format.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "form2fit/common/error.h"

namespace form2fit::eval {

OrbView MakeOrbView(const perception::Heightmap& object_half, const cv::Mat& mask, const geometry::Workspace& ws, const OrbOptions& options) {
  if (mask.type() != CV_8UC1 || mask.rows != object_half.rows() || mask.cols != object_half.cols())
    throw InputError(fmt::format("ORB-PE: mask: must be {}x{} (cols x rows) 8-bit like the object half, got {}x{} type {}", object_half.cols(),
                                 object_half.rows(), mask.cols, mask.rows, mask.type()));
  OrbView view;
  view.cells = cv::countNonZero(mask);
  if (view.cells == 0) return view;
  const cv::Rect box = cv::boundingRect(mask);
  const int m = options.margin_cells;
  const cv::Rect crop = (box + cv::Size(2 * m, 2 * m) - cv::Point(m, m)) & cv::Rect(0, 0, mask.cols, mask.rows);
  const int up = options.upsample;
  cv::Mat gray, near_mask;
  cv::resize(object_half.gray(crop), gray, cv::Size(), up, up, cv::INTER_LINEAR);
  // Features on the object and its outline: the mask grown by two cells.
  cv::dilate(mask(crop), near_mask, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
  cv::resize(near_mask, near_mask, gray.size(), 0, 0, cv::INTER_NEAREST);
  cv::Ptr<cv::ORB> orb = cv::ORB::create(options.features, 1.2f, 4, 31, 0, 2, cv::ORB::HARRIS_SCORE, 31, options.fast_threshold);
  orb->detectAndCompute(gray, near_mask, view.keypoints, view.descriptors);
  const int half = ws.half_cols();
  for (const auto& k : view.keypoints) {
    // Upsampled pixel centre (x, y) -> continuous cell (col, row) of the crop, then of the grid.
    const double col = (k.pt.x + 0.5) / up + crop.x, row = (k.pt.y + 0.5) / up + crop.y;
    view.points_W.push_back(ws.CellCenter(row - 0.5, col - 0.5 + half));
  }
  return view;
}

OrbMatch MatchOrb(const OrbView& observed, const OrbView& canonical, const OrbOptions& options) {
  OrbMatch out;
  if (observed.descriptors.empty() || canonical.descriptors.empty()) return out;
  cv::BFMatcher matcher(cv::NORM_HAMMING, /*crossCheck=*/true);
  std::vector<cv::DMatch> matches;
  matcher.match(observed.descriptors, canonical.descriptors, matches);
  std::vector<Eigen::Vector2d> src, dst;
  for (const auto& m : matches) {
    src.push_back(observed.points_W[static_cast<size_t>(m.queryIdx)]);
    dst.push_back(canonical.points_W[static_cast<size_t>(m.trainIdx)]);
  }
  out.matches = static_cast<int>(matches.size());
  out.fit = geometry::FitRigid2Ransac(src, dst, options.ransac);
  out.valid = out.fit.valid;
  return out;
}

}  // namespace form2fit::eval
