#include "form2fit/planning/shape_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "form2fit/common/statistics.h"
#include "form2fit/geometry/transform.h"
#include "form2fit/nn/inputs.h"

namespace form2fit::planning {

namespace {

/// Depth given to points that leave the kit half (metres): well outside any recess.
constexpr double kOffGridDepth = -0.02;
/// The coarsest search grid (radians, metres), on which the other turns are screened too.
constexpr double kScreenTurn = 3 * M_PI / 180, kScreenShift = 0.002;
/// The coarser search levels use the footprint thinned to about this many points.
constexpr size_t kSparsePoints = 150, kMediumPoints = 400;

/// The recess field sampled bilinearly at continuous cell coordinates (row, col) of cell corners.
double Sample(const cv::Mat& field, double row, double col) {
  // Values live at cell centres.
  const double r = row - 0.5, c = col - 0.5;
  const int r0 = static_cast<int>(std::floor(r)), c0 = static_cast<int>(std::floor(c));
  if (r0 < 0 || c0 < 0 || r0 + 1 >= field.rows || c0 + 1 >= field.cols) return kOffGridDepth;
  const double fr = r - r0, fc = c - c0;
  const float* a = field.ptr<float>(r0);
  const float* b = field.ptr<float>(r0 + 1);
  return (1 - fr) * ((1 - fc) * a[c0] + fc * a[c0 + 1]) + fr * ((1 - fc) * b[c0] + fc * b[c0 + 1]);
}

struct Pose {
  double turn = 0;                                  ///< radians, absolute tool turn.
  Eigen::Vector2d q = Eigen::Vector2d::Zero();      ///< W, metres.
  double score = -1e9;
};

class Scorer {
 public:
  Scorer(const std::vector<Eigen::Vector2d>& footprint, const Eigen::Vector2d& p, const cv::Mat& recess, const geometry::Workspace& ws,
         const ShapeFitOptions& o, double turn_move_cost)
      : recess_(recess), ws_(ws), saturation_(o.saturation), outside_weight_(o.outside_weight), shift_cost_(o.move_cost) {
    for (const auto& w : footprint) arms_.push_back(w - p);
    // A turn moves the footprint's points by their distance from its centroid times the angle:
    // its cost is that of the root-mean-square move, so small and large objects pay alike.
    const Eigen::Vector2d c = Centroid();
    double sum = 0;
    for (const auto& a : arms_) sum += (a - c).squaredNorm();
    turn_cost_ = turn_move_cost * std::sqrt(sum / static_cast<double>(std::max<size_t>(1, arms_.size())));
    for (const auto& [n, thinned] : {std::pair{kSparsePoints, &sparse_}, std::pair{kMediumPoints, &medium_}}) {
      const size_t stride = std::max<size_t>(1, arms_.size() / n);
      for (size_t i = 0; i < arms_.size(); i += stride) thinned->push_back(arms_[i]);
    }
  }

  enum class Points { kSparse, kMedium, kAll };

  /// The best pose over a grid of turns and shifts around `centre`, on the footprint as thinned.
  /// The score is the fit less the cost of the change from `reference` (turn and shift).
  Pose Search(const Pose& centre, double turn_range, double turn_step, double shift_range, double shift_step, Points points,
              const Pose& reference) const {
    const std::vector<Eigen::Vector2d>& arms = points == Points::kSparse ? sparse_ : points == Points::kMedium ? medium_ : arms_;
    const int nt = static_cast<int>(std::round(turn_range / turn_step)), ns = static_cast<int>(std::round(shift_range / shift_step));
    const double px = ws_.pixel_size();
    Pose best;
    std::vector<Eigen::Vector2d> cells(arms.size());
    for (int it = -nt; it <= nt; ++it) {
      const double turn = centre.turn + it * turn_step;
      const Eigen::Rotation2Dd R(turn);
      for (size_t i = 0; i < arms.size(); ++i) cells[i] = ws_.CellOf(centre.q + R * arms[i]);
      for (int iy = -ns; iy <= ns; ++iy)
        for (int ix = -ns; ix <= ns; ++ix) {
          // A shift in W of (ix, iy) steps is (iy, ix) steps in (row, col).
          const double dr = iy * shift_step / px, dc = ix * shift_step / px;
          double sum = 0;
          for (const auto& c : cells) {
            const double d = Sample(recess_, c.x() + dr, c.y() + dc);
            sum += d >= 0 ? std::min(d, saturation_) : outside_weight_ * d;
          }
          const Eigen::Vector2d q = centre.q + Eigen::Vector2d(ix * shift_step, iy * shift_step);
          const double cost = turn_cost_ * std::abs(turn - reference.turn) + shift_cost_ * (q - reference.q).norm();
          const double score = sum / static_cast<double>(cells.size()) - cost;
          if (score > best.score) best = {turn, q, score};
        }
    }
    return best;
  }

  double Score(const Pose& pose) const { return Search(pose, 0, 1, 0, 1, Points::kAll, pose).score; }

  /// Three levels, each a grid around the last one's best at a third of its step: turns of 3, 1
  /// and 1/3 degrees, shifts of 2, 2/3 and 2/9 mm, on more footprint points each time.
  Pose Fit(const Pose& start, const ShapeFitOptions& o) const {
    const Pose a = Search(start, o.max_turn, kScreenTurn, o.max_shift, kScreenShift, Points::kSparse, start);
    const Pose b = Search(a, kScreenTurn, kScreenTurn / 3, kScreenShift, kScreenShift / 3, Points::kMedium, start);
    return Search(b, kScreenTurn / 3, kScreenTurn / 9, kScreenShift / 3, kScreenShift / 9, Points::kAll, start);
  }

  Eigen::Vector2d Centroid() const {
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (const auto& a : arms_) m += a;
    return m / static_cast<double>(std::max<size_t>(1, arms_.size()));
  }

 private:
  const cv::Mat& recess_;
  const geometry::Workspace& ws_;
  double saturation_, outside_weight_, turn_cost_, shift_cost_;
  std::vector<Eigen::Vector2d> arms_, sparse_, medium_;  ///< footprint points minus the pick point; thinned.
};

/// The recess's holes (its positive cells' 4-connected components), labelled once per fit.
class Holes {
 public:
  explicit Holes(const cv::Mat& recess) : n_(cv::connectedComponents(recess > 0, labels_, 4, CV_32S)), area_(n_, 0) {
    for (int r = 0; r < labels_.rows; ++r)
      for (int c = 0; c < labels_.cols; ++c) ++area_[labels_.at<int32_t>(r, c)];
  }

  /// Cells of the hole that most of the footprint lands in under `pose`, per footprint cell; 0
  /// when it lands in none.
  double PerFootprintCell(const std::vector<Eigen::Vector2d>& footprint, const Eigen::Vector2d& p, const Pose& pose,
                          const geometry::Workspace& ws) const {
    std::vector<int> landed(n_, 0);
    const Eigen::Rotation2Dd R(pose.turn);
    for (const auto& w : footprint) {
      const Eigen::Vector2d rc = ws.CellOf(pose.q + R * (w - p));
      const int r = static_cast<int>(std::floor(rc.x())), c = static_cast<int>(std::floor(rc.y()));
      if (r >= 0 && r < labels_.rows && c >= 0 && c < labels_.cols) ++landed[labels_.at<int32_t>(r, c)];
    }
    int hole = 0, most = 0;
    for (int l = 1; l < n_; ++l)
      if (landed[l] > most) most = landed[l], hole = l;
    return hole == 0 ? 0 : static_cast<double>(area_[hole]) / static_cast<double>(footprint.size());
  }

 private:
  cv::Mat labels_;
  int n_;
  std::vector<int> area_;
};

}  // namespace

cv::Mat HoleDistance(const perception::Heightmap& kit, double level, double pixel_size) {
  cv::Mat field(kit.rows(), kit.cols(), CV_32FC1, cv::Scalar(kOffGridDepth));
  const cv::Mat low = kit.height < level;
  // Low regions that reach the border are the table around the kit, not a hole in it.
  cv::Mat labels;
  const int n = cv::connectedComponents(low, labels, 4, CV_32S);
  std::vector<bool> table(n, false);
  for (int r = 0; r < labels.rows; ++r) table[labels.at<int32_t>(r, 0)] = table[labels.at<int32_t>(r, labels.cols - 1)] = true;
  for (int c = 0; c < labels.cols; ++c) table[labels.at<int32_t>(0, c)] = table[labels.at<int32_t>(labels.rows - 1, c)] = true;
  cv::Mat hole = cv::Mat::zeros(low.size(), CV_8UC1);
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (const int l = labels.at<int32_t>(r, c); l > 0 && !table[l]) hole.at<uint8_t>(r, c) = 255;
  if (cv::countNonZero(hole) == 0) return field;
  cv::Mat inside, outside;
  cv::distanceTransform(hole, inside, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::distanceTransform(~hole, outside, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  // Distances to the nearest cell centre of the other kind; the edge lies half a cell nearer.
  for (int r = 0; r < field.rows; ++r)
    for (int c = 0; c < field.cols; ++c)
      field.at<float>(r, c) = static_cast<float>(
          pixel_size * (hole.at<uint8_t>(r, c) ? inside.at<float>(r, c) - 0.5 : -(outside.at<float>(r, c) - 0.5)));
  return field;
}

ShapeFit FitShape(const std::vector<Eigen::Vector2d>& footprint, const Eigen::Vector2d& p, double theta, const Eigen::Vector2d& q,
                  const perception::Heightmap& kit, const geometry::Workspace& ws, const ShapeFitOptions& o) {
  ShapeFit out;
  if (footprint.empty()) return out;
  // The floor the plan aims at: a quantile of the kit heights under the planned footprint.
  std::vector<double> under;
  const Eigen::Rotation2Dd R(theta);
  for (const auto& w : footprint) {
    const Eigen::Vector2d rc = ws.CellOf(q + R * (w - p));
    const int r = static_cast<int>(std::floor(rc.x())), c = static_cast<int>(std::floor(rc.y()));
    if (r >= 0 && r < kit.rows() && c >= 0 && c < kit.cols()) under.push_back(kit.height.at<float>(r, c));
  }
  if (under.size() < footprint.size() / 2) return out;  // the plan leaves the kit half
  const auto at = under.begin() + static_cast<std::ptrdiff_t>(o.floor_quantile * (under.size() - 1));
  std::nth_element(under.begin(), at, under.end());
  out.floor = *at;
  const cv::Mat recess = HoleDistance(kit, out.floor + o.floor_tolerance, ws.pixel_size());
  double deepest = 0;
  cv::minMaxLoc(recess, nullptr, &deepest);
  if (deepest <= 0) return out;
  const Pose planned{theta, q};
  const Holes holes(recess);
  const double planned_hole = holes.PerFootprintCell(footprint, p, planned, ws);
  out.tight = planned_hole >= 1 && planned_hole < o.tight_hole;
  const Scorer scorer(footprint, p, recess, ws, o, out.tight ? o.tight_turn_cost : o.move_cost);
  out.planned_score = scorer.Score(planned);
  Pose best = scorer.Fit(planned, o);
  out.fitted_score = best.score;
  out.hole_to_footprint = holes.PerFootprintCell(footprint, p, best, ws);
  // A footprint deep inside the hole everywhere, a hole much wider than the footprint (an upper
  // layer's cavity), or one seen smaller than the object, tells nothing from the walls: the
  // descriptors' turn stands.
  const bool hole_informs = (o.min_hole <= 0 || out.hole_to_footprint >= o.min_hole) && (o.max_hole <= 0 || out.hole_to_footprint < o.max_hole);
  if (o.turns > 1 && best.score < o.informative * o.saturation && hole_informs) {
    // The other turns, each about the footprint's centroid so that the body lands where it was
    // planned to; each screened coarsely over its share of the circle. The best of them and the
    // half turn are refined; one is taken when it beats the plan's by its margin.
    const Eigen::Vector2d body = q + Eigen::Rotation2Dd(theta) * scorer.Centroid();
    const double share = std::min(o.max_turn, M_PI / o.turns);
    auto start_at = [&](double turn) { return Pose{theta + turn, body - Eigen::Rotation2Dd(theta + turn) * scorer.Centroid()}; };
    Pose other;
    double other_turn = 0;
    const bool has_half = o.turns % 2 == 0;
    for (int k = 1; k < o.turns; ++k) {
      if (has_half && 2 * k == o.turns) continue;
      const double turn = 2 * M_PI * k / o.turns;
      const Pose start = start_at(turn);
      const Pose screened = scorer.Search(start, share, kScreenTurn, 2 * kScreenShift, kScreenShift, Scorer::Points::kSparse, start);
      if (screened.score > other.score) other = screened, other_turn = turn;
    }
    struct Option {
      Pose pose;
      double turn, margin;
    };
    std::vector<Option> options;
    if (o.turns > 2) options.push_back({scorer.Fit(other, o), other_turn, o.turn_margin});
    if (has_half) options.push_back({scorer.Fit(start_at(M_PI), o), M_PI, o.half_turn_margin});
    double gain = 0;
    for (size_t i = 0; i < options.size(); ++i) {
      const Option& x = options[i];
      if (i == 0 || x.pose.score > out.alternative_score) {
        out.alternative_turn = geometry::WrapAngle(x.turn);
        out.alternative_score = x.pose.score;
      }
      if (const double g = x.pose.score - x.margin - best.score; g > gain) {
        gain = g;
        best = x.pose;
        out.turned = true;
      }
    }
  }
  out.valid = true;
  out.theta = geometry::WrapAngle(best.turn);
  out.q = best.q;
  out.score = best.score;
  return out;
}

Json ShapeFit::ToJson() const {
  return {{"applied", valid},
          {"floor_mm", floor * 1e3},
          {"score_mm", score * 1e3},
          {"planned_score_mm", planned_score * 1e3},
          {"fitted_score_mm", fitted_score * 1e3},
          {"hole_to_footprint", hole_to_footprint},
          {"tight", tight},
          {"alternative_turn_deg", alternative_turn * 180 / M_PI},
          {"alternative_score_mm", alternative_score * 1e3},
          {"turned", turned}};
}

}  // namespace form2fit::planning
