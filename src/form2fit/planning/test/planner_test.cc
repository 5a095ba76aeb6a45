#include "form2fit/planning/planner.h"

#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"
#include "form2fit/nn/inputs.h"
#include "form2fit/nn/options.h"
#include "form2fit/planning/test/random_descriptors.h"

namespace form2fit::planning {
namespace {

using testing::RandomMap;

void Set(nn::DescriptorMap& m, int r, int c, const float* v) { std::copy(v, v + m.dim, m.data.begin() + (static_cast<size_t>(r) * m.cols + c) * m.dim); }

/// A kit stream of R rotation images of S x S pixels, its window centred at `centre`, whose pixel
/// (r, c) in rotation k's image is described by field(k, r, c) (dim values).
nn::KitDescriptorSet FieldKit(int R, int S, const Eigen::Vector2d& centre, int dim, const std::function<std::vector<float>(int, int, int)>& field) {
  nn::KitDescriptorSet kit;
  kit.window.centre = centre;
  kit.window.size = S;
  for (int k = 0; k < R; ++k) {
    nn::DescriptorMap m;
    m.rows = m.cols = S;
    m.dim = dim;
    for (int r = 0; r < S; ++r)
      for (int c = 0; c < S; ++c) {
        const std::vector<float> v = field(k, r, c);
        m.data.insert(m.data.end(), v.begin(), v.end());
      }
    kit.rotations.push_back(m);
  }
  return kit;
}

/// A kit stream of R random rotation images of S x S pixels (RandomMap), its window centred at
/// `centre`.
nn::KitDescriptorSet RandomKit(int R, int S, const Eigen::Vector2d& centre, int dim, std::mt19937& gen) {
  nn::KitDescriptorSet kit;
  kit.window.centre = centre;
  kit.window.size = S;
  for (int k = 0; k < R; ++k) kit.rotations.push_back(RandomMap(S, S, dim, gen));
  return kit;
}

/// The pixel of rotation k's image that kit-half pixel `place` (its centre) maps to.
Eigen::Vector2i RotatedPixel(const nn::KitDescriptorSet& kit, const Eigen::Vector2i& place, int k) {
  const int R = static_cast<int>(kit.rotations.size()), S = kit.window.size;
  const Eigen::Vector2d u = nn::RotatePoint(kit.window.ToWindow(place.cast<double>() + Eigen::Vector2d(0.5, 0.5)), nn::RotationAngle(k, R), S, S);
  return {static_cast<int>(std::floor(u.x())), static_cast<int>(std::floor(u.y()))};
}

/// The object patch's distance by its definition: the mean over the offsets `pick_row` weighs of
/// squared descriptor distances between the object at pick + offset and rotation image `kit` at
/// centre + offset, a kit pixel off the image reading as the zero descriptor (counted in
/// `off_image`).
double PatchMeanSquaredDistance(const nn::DescriptorMap& object, const nn::DescriptorMap& kit, const Eigen::Vector2i& pick,
                                const Eigen::Vector2i& centre, const PatchWeights& patch, Eigen::Index pick_row, int& off_image) {
  double sum = 0, n = 0;
  off_image = 0;
  for (size_t o = 0; o < patch.offsets.size(); ++o) {
    if (patch.weights(pick_row, static_cast<Eigen::Index>(o)) == 0) continue;
    const Eigen::Vector2i a = pick + patch.offsets[o], b = centre + patch.offsets[o];
    const bool inside = b.x() >= 0 && b.x() < kit.rows && b.y() >= 0 && b.y() < kit.cols;
    off_image += !inside;
    for (int x = 0; x < object.dim; ++x) sum += std::pow(object.at(a.x(), a.y())[x] - (inside ? kit.at(b.x(), b.y())[x] : 0.f), 2);
    n += 1;
  }
  return sum / n;
}

/// OMP_NUM_THREADS (the planner's InferenceThreads) set for the scope, restored after.
class ScopedOmpThreads {
 public:
  explicit ScopedOmpThreads(const char* threads) {
    const char* now = std::getenv("OMP_NUM_THREADS");
    had_ = now != nullptr;
    if (had_) saved_ = now;
    setenv("OMP_NUM_THREADS", threads, 1);
  }
  ~ScopedOmpThreads() {
    if (had_) {
      setenv("OMP_NUM_THREADS", saved_.c_str(), 1);
    } else {
      unsetenv("OMP_NUM_THREADS");
    }
  }
  ScopedOmpThreads(const ScopedOmpThreads&) = delete;
  ScopedOmpThreads& operator=(const ScopedOmpThreads&) = delete;

 private:
  bool had_ = false;
  std::string saved_;
};

TEST(Planner, TheMatchingPairAndRotationWin) {
  std::mt19937 gen(4);
  const int rows = 24, cols = 16, dim = 8, R = 20, S = 20;
  const nn::DescriptorMap object = RandomMap(rows, cols, dim, gen);
  nn::KitDescriptorSet kit = RandomKit(R, S, {12, 9}, dim, gen);  // a window centred off the half's centre
  std::vector<Candidate> picks, places;
  for (int i = 0; i < 10; ++i) picks.push_back({Eigen::Vector2i(2 + i, 3 + i % 5), 0.9f});
  for (int j = 0; j < 12; ++j) places.push_back({Eigen::Vector2i(8 + j % 6, 5 + j / 6), 0.8f});
  // The object pixel of pick 7 appears in rotation 13's image where place 4 moved.
  const int k_true = 13, i_true = 7, j_true = 4;
  const Eigen::Vector2i u = RotatedPixel(kit, places[j_true].pixel, k_true);
  Set(kit.rotations[k_true], u.x(), u.y(), object.at(picks[i_true].pixel.x(), picks[i_true].pixel.y()));
  const MatchResult m = MatchCandidates(object, kit, picks, places);
  EXPECT_EQ(m.pick, i_true);
  EXPECT_EQ(m.place, j_true);
  EXPECT_EQ(m.rotation, k_true);
  EXPECT_NEAR(m.distance, 0.0, 1e-3);
}

TEST(Planner, RotationsSpreadOverThreadsGiveWhatOneThreadGivesTiesToTheFirst) {
  std::mt19937 gen(6);
  const int rows = 24, cols = 16, dim = 8, R = 7, S = 20;
  const nn::DescriptorMap object = RandomMap(rows, cols, dim, gen);
  // The place's centre is the window's: every turn keeps it at pixel (10, 10). Rotations 2 and 5
  // hold the pick's descriptor there: a tie the lower rotation must win on any number of threads.
  nn::KitDescriptorSet kit = RandomKit(R, S, {10.5, 10.5}, dim, gen);
  std::vector<Candidate> picks, places;
  for (int i = 0; i < 6; ++i) picks.push_back({Eigen::Vector2i(3 + i, 2 + i), 0.9f});
  places.push_back({Eigen::Vector2i(10, 10), 0.8f});
  for (const int k : {2, 5}) Set(kit.rotations[k], 10, 10, object.at(picks[3].pixel.x(), picks[3].pixel.y()));
  std::vector<MatchResult> results;
  for (const char* threads : {"1", "2", "7"}) {
    const ScopedOmpThreads scoped(threads);
    results.push_back(MatchCandidates(object, kit, picks, places));
  }
  for (const MatchResult& m : results) {
    EXPECT_EQ(m.rotation, 2);
    EXPECT_EQ(m.pick, 3);
    EXPECT_EQ(m.place, 0);
    ASSERT_EQ(m.distances.size(), static_cast<size_t>(R));
    for (int k = 0; k < R; ++k) EXPECT_TRUE(m.distances[k] == results[0].distances[k]) << "rotation " << k;
  }
}

TEST(Planner, VectorisedDistancesEqualThePairByPairDefinition) {
  std::mt19937 gen(9);
  const int rows = 20, cols = 14, dim = 5, R = 4, S = 18;
  const nn::DescriptorMap object = RandomMap(rows, cols, dim, gen);
  const nn::KitDescriptorSet kit = RandomKit(R, S, {10, 6}, dim, gen);
  std::vector<Candidate> picks = {{{1, 1}, 1}, {{5, 7}, 1}, {{19, 13}, 1}}, places = {{{0, 0}, 1}, {{10, 7}, 1}, {{19, 0}, 1}};
  const MatchResult m = MatchCandidates(object, kit, picks, places);
  for (int k = 0; k < R; ++k)
    for (size_t i = 0; i < picks.size(); ++i)
      for (size_t j = 0; j < places.size(); ++j) {
        const Eigen::Vector2i u = RotatedPixel(kit, places[j].pixel, k);
        const int r = u.x(), c = u.y();
        const float got = m.distances[k](static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
        if (r < 0 || r >= S || c < 0 || c >= S) {
          EXPECT_TRUE(std::isinf(got));
          continue;
        }
        double d2 = 0;
        for (int x = 0; x < dim; ++x) {
          const double diff = object.at(picks[i].pixel.x(), picks[i].pixel.y())[x] - kit.rotations[k].at(r, c)[x];
          d2 += diff * diff;
        }
        EXPECT_NEAR(got, std::sqrt(d2), 1e-4) << k << " " << i << " " << j;
      }
}

TEST(Planner, ObjectPatchWeighsOnlyThePicksOwnRegion) {
  // Two objects side by side; the pick on object 1 must not count object 2's pixels.
  cv::Mat regions = cv::Mat::zeros(12, 12, CV_32SC1);
  regions(cv::Rect(0, 0, 6, 12)).setTo(1);   // cols 0..5
  regions(cv::Rect(7, 0, 5, 12)).setTo(2);   // cols 7..11
  const std::vector<Candidate> picks = {{{6, 3}, 1}, {{6, 6}, 1}};  // on object 1; on the gap
  const PatchWeights p = ObjectPatch(picks, regions, 4, 2);
  ASSERT_EQ(p.offsets.front(), Eigen::Vector2i(0, 0));
  EXPECT_TRUE(p.squared);
  for (size_t o = 0; o < p.offsets.size(); ++o) {
    const Eigen::Vector2i& off = p.offsets[o];
    EXPECT_LE(off.squaredNorm(), 16);
    EXPECT_EQ(off.x() % 2, 0);
    EXPECT_EQ(off.y() % 2, 0);
    const Eigen::Vector2i q = picks[0].pixel + off;
    const bool own = q.x() >= 0 && q.x() < 12 && q.y() >= 0 && q.y() < 6;
    EXPECT_EQ(p.weights(0, static_cast<Eigen::Index>(o)), own ? 1.f : 0.f) << off.transpose();
    // The pick on no region weighs itself only.
    EXPECT_EQ(p.weights(1, static_cast<Eigen::Index>(o)), o == 0 ? 1.f : 0.f);
  }
}

TEST(Planner, ObjectPatchDistanceIsTheWeightedMeanOfSquaredDistances) {
  std::mt19937 gen(21);
  const int dim = 4, R = 3, S = 16;
  const nn::DescriptorMap object = RandomMap(14, 14, dim, gen);
  const nn::KitDescriptorSet kit = RandomKit(R, S, {8, 8}, dim, gen);
  cv::Mat regions = cv::Mat::zeros(14, 14, CV_32SC1);
  regions(cv::Rect(3, 3, 7, 6)).setTo(1);
  const std::vector<Candidate> picks = {{{5, 5}, 1}}, places = {{{7, 8}, 1}, {{4, 9}, 1}};
  const PatchWeights patch = ObjectPatch(picks, regions, 3, 1);
  const MatchResult m = MatchCandidates(object, kit, picks, places, patch);
  for (int k = 0; k < R; ++k)
    for (size_t j = 0; j < places.size(); ++j) {
      int off_image = 0;
      const double expected = PatchMeanSquaredDistance(object, kit.rotations[k], picks[0].pixel, RotatedPixel(kit, places[j].pixel, k), patch, 0, off_image);
      ASSERT_EQ(off_image, 0) << "the whole patch on the image";
      EXPECT_GT(patch.weights.row(0).sum(), 10);
      EXPECT_NEAR(m.distances[k](0, static_cast<Eigen::Index>(j)), expected, 1e-3) << k << " " << j;
    }
}

TEST(Planner, ObjectPatchOffsetsOffTheKitImageCountAsZeroDescriptorsOnAnyNumberOfThreads) {
  // A place one pixel inside the kit image's corner: most of its patch falls off the image, where
  // the kit's descriptor counts as zero (the place itself is on it, so the pair is valid).
  std::mt19937 gen(23);
  const int dim = 4, R = 4, S = 12;
  const nn::DescriptorMap object = RandomMap(14, 14, dim, gen);
  // Window pixel = half pixel + (-0.5, -0.5): place (1, 1)'s centre is at (1, 1) of the image.
  const nn::KitDescriptorSet kit = RandomKit(R, S, {6.5, 6.5}, dim, gen);
  cv::Mat regions = cv::Mat::zeros(14, 14, CV_32SC1);
  regions(cv::Rect(2, 2, 9, 9)).setTo(1);
  const std::vector<Candidate> picks = {{{6, 6}, 1}}, places = {{{1, 1}, 1}, {{6, 6}, 1}};
  const PatchWeights patch = ObjectPatch(picks, regions, 4, 2);
  for (const char* threads : {"1", "3"}) {
    const ScopedOmpThreads scoped(threads);
    const MatchResult m = MatchCandidates(object, kit, picks, places, patch);
    for (int k = 0; k < R; ++k)
      for (size_t j = 0; j < places.size(); ++j) {
        const Eigen::Vector2i c = RotatedPixel(kit, places[j].pixel, k);
        ASSERT_TRUE(c.x() >= 0 && c.x() < S && c.y() >= 0 && c.y() < S);
        int off_image = 0;
        const double expected = PatchMeanSquaredDistance(object, kit.rotations[k], picks[0].pixel, c, patch, 0, off_image);
        if (j == 0) {
          EXPECT_GT(off_image, 3) << "turn " << k;
        }
        EXPECT_NEAR(m.distances[k](0, static_cast<Eigen::Index>(j)), expected, 1e-3) << threads << " threads, turn " << k << ", place " << j;
      }
  }
}

TEST(Planner, SubBinTurnRecoversAKnownOffsetFromNeighbouringDistances) {
  // Distances that grow with the square of the turn error, as the placement score does near its
  // minimum: the true turn 9 degrees past bin 5 (18-degree bins) and 5 degrees before bin 11.
  const double bin = 18;
  for (const double truth_deg : {5 * bin + 9, 11 * bin - 5, 3 * bin}) {
    auto d = [&](int k) { return 0.3 + 0.002 * std::pow(k * bin - truth_deg, 2); };
    const int best = static_cast<int>(std::lround(truth_deg / bin - 1e-9));
    const double offset = SubBinOffset(d(best - 1), d(best), d(best + 1));
    EXPECT_NEAR((best + offset) * bin, truth_deg, 1e-6);
  }
  // No minimum (flat, concave or not finite): no offset.
  EXPECT_EQ(SubBinOffset(1, 1, 1), 0);
  EXPECT_EQ(SubBinOffset(1, 2, 1), 0);
  EXPECT_EQ(SubBinOffset(std::numeric_limits<double>::infinity(), 1, 2), 0);
}

TEST(Planner, SubPixelPlaceRecoversAKnownPointBetweenPixels) {
  // A kit image whose descriptors are their own pixel coordinates (a linear field), so the squared
  // distance to an object descriptor grows with the square of the distance from one point: the
  // point where the object's pick pixel truly lands, between pixels. The refinement must find it
  // in the rotation's image and turn it back into the kit half.
  const int R = 20, S = 24, dim = 2;
  const nn::KitDescriptorSet kit = FieldKit(R, S, {13, 10}, dim, [](int, int r, int c) { return std::vector<float>{r + 0.5f, c + 0.5f}; });
  const Eigen::Vector2i pick(3, 4);
  const PatchWeights patch = GridPatch(1, 0);
  for (const int k : {0, 7, 13}) {
    const double angle = nn::RotationAngle(k, R);
    const Eigen::Vector2d truth(12.8, 9.35);  // kit half, network pixels
    const Eigen::Vector2d u = nn::RotatePoint(kit.window.ToWindow(truth), angle, S, S);
    nn::DescriptorMap object;
    object.rows = object.cols = 8;
    object.dim = dim;
    object.data.assign(static_cast<size_t>(8 * 8 * dim), 0.f);
    const float at_truth[2] = {static_cast<float>(u.x()), static_cast<float>(u.y())};
    Set(object, pick.x(), pick.y(), at_truth);
    // The network pixel the search would choose: the one holding the truth.
    const Eigen::Vector2i place(12, 9);
    // Single-pixel distances are not squared: sqrt of a quadratic, whose parabola is no longer
    // exact; squared ones are (the object patch's kind).
    PatchWeights squared = patch;
    squared.squared = true;
    const Eigen::Vector2d got = SubPixelPlace(object, kit, pick, squared, 0, place, k);
    EXPECT_NEAR((got - truth).norm(), 0.0, 1e-3) << "rotation " << k;
    // Unrefined, the place is the pixel's centre: 0.34 pixels off.
    EXPECT_GT((place.cast<double>() + Eigen::Vector2d(0.5, 0.5) - truth).norm(), 0.3);
    // The distance it refines is MatchCandidates' own at the pixel the place maps to.
    const MatchResult m = MatchCandidates(object, kit, {{pick, 1}}, {{place, 1}}, squared);
    const Eigen::Vector2d mapped = nn::RotatePoint(kit.window.ToWindow(place.cast<double>() + Eigen::Vector2d(0.5, 0.5)), angle, S, S);
    EXPECT_NEAR(m.distances[k](0, 0),
                PairDistanceAt(object, kit.rotations[k], pick, squared, 0,
                               Eigen::Vector2i(static_cast<int>(std::floor(mapped.x())), static_cast<int>(std::floor(mapped.y())))),
                1e-3);
  }
}

TEST(Planner, RefinePairFindsAPlaceBetweenPixelsAndATurnBetweenBinsFromANeighbouringBin) {
  // Each rotation's image describes a pixel by the kit-half point it shows (a linear field, which
  // bilinear sampling reproduces exactly) and by its rotation (a third component, s k), so the
  // squared distance to an object descriptor (truth, s k*) is |point - truth|^2 + s^2 (k - k*)^2:
  // least at the true place in every image, and a parabola over the bins. Started one bin off and
  // from the wrong pixel, the refinement must come to the nearest bin, the place within its grid
  // (an eighth of a pixel) and the turn's fraction.
  const int R = 20, S = 24, dim = 3;
  const double s = 0.5;
  const Eigen::Vector2d truth(12.8, 9.35);  // kit half, network pixels
  const double k_star = 7.3;
  nn::KitWindow window;
  window.centre = {13, 10};
  window.size = S;
  const nn::KitDescriptorSet kit = FieldKit(R, S, window.centre, dim, [&](int k, int r, int c) {
    const Eigen::Vector2d shown = window.FromWindow(nn::RotatePoint(Eigen::Vector2d(r + 0.5, c + 0.5), -nn::RotationAngle(k, R), S, S));
    return std::vector<float>{static_cast<float>(shown.x()), static_cast<float>(shown.y()), static_cast<float>(s * k)};
  });
  nn::DescriptorMap object;
  object.rows = object.cols = 8;
  object.dim = dim;
  object.data.assign(static_cast<size_t>(8 * 8 * dim), 0.f);
  const Eigen::Vector2i pick(3, 4);
  const float at_truth[3] = {static_cast<float>(truth.x()), static_cast<float>(truth.y()), static_cast<float>(s * k_star)};
  Set(object, pick.x(), pick.y(), at_truth);
  PatchWeights patch = GridPatch(1, 0);
  patch.squared = true;
  // The linear field is what the sampling reads.
  const Eigen::Vector2d u7 = nn::RotatePoint(kit.window.ToWindow(truth), nn::RotationAngle(7, R), S, S);
  EXPECT_NEAR(InterpolatedPairDistance(object, kit.rotations[7], pick, patch, 0, u7), std::pow(s * 0.3, 2), 1e-4);
  const RefinedPair got = RefinePair(object, kit, pick, patch, 0, Eigen::Vector2i(11, 10), 8);
  EXPECT_EQ(got.rotation, 7);
  EXPECT_LT((got.place - truth).norm(), 0.1);
  EXPECT_NEAR(got.rotation + got.rotation_offset, k_star, 0.02);
  // Off the image: no distance.
  EXPECT_TRUE(std::isinf(InterpolatedPairDistance(object, kit.rotations[0], pick, patch, 0, Eigen::Vector2d(-1, 3))));
}

TEST(Planner, CandidatesFollowTheThresholdTopKAndMask) {
  cv::Mat logits(4, 4, CV_32FC1, cv::Scalar(-20.0f));  // probability ~0
  logits.at<float>(1, 1) = 5;                            // ~0.993
  logits.at<float>(2, 3) = 0;                            // 0.5: above 10% of the max
  logits.at<float>(3, 0) = -3;                           // 0.047: below
  PlannerOptions o;
  auto c = SelectCandidates(logits, o, cv::Mat());
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].pixel, Eigen::Vector2i(1, 1));
  EXPECT_EQ(c[1].pixel, Eigen::Vector2i(2, 3));
  o.top_k = 3;
  c = SelectCandidates(logits, o, cv::Mat());
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[2].pixel, Eigen::Vector2i(3, 0));
  cv::Mat mask = cv::Mat::ones(4, 4, CV_8UC1);
  mask.at<uint8_t>(1, 1) = 0;
  o.top_k = 0;
  c = SelectCandidates(logits, o, mask);
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].pixel, Eigen::Vector2i(2, 3));
  // An explicit k (the picks' own) overrides the options' rule.
  c = SelectCandidates(logits, o, cv::Mat(), 1);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].pixel, Eigen::Vector2i(1, 1));
}

TEST(Planner, ConfidentMapsAreRankedByLogitNotBySaturatedProbability) {
  cv::Mat logits(1, 4, CV_32FC1, cv::Scalar(-20.0f));
  logits.at<float>(0, 0) = 25;  // both read 1.0f as probabilities
  logits.at<float>(0, 2) = 40;
  PlannerOptions o;
  const auto c = SelectCandidates(logits, o, cv::Mat(), 1);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].pixel, Eigen::Vector2i(0, 2));
}

/// A 60 x 60-cell half (2 mm cells) of bare table.
perception::Heightmap EmptyHalf() {
  perception::Heightmap half;
  half.gray = cv::Mat::zeros(60, 60, CV_8UC1);
  half.height = cv::Mat::zeros(60, 60, CV_32FC1);
  return half;
}

/// The same with a 40 x 40 mm box 20 mm tall on the table.
perception::Heightmap HalfWithABox() {
  perception::Heightmap half = EmptyHalf();
  half.height(cv::Rect(10, 10, 20, 20)).setTo(0.02);
  return half;
}

TEST(Planner, FlatPicksAreOnFlatTopsAwayFromEdgesAndRidges) {
  // The box and a 4 mm wide ridge (20 mm tall) on the table, 2 mm cells, network pixels of 2
  // cells: a cup of 6 mm radius seals on the box's middle only.
  perception::Heightmap half = HalfWithABox();
  half.height(cv::Rect(44, 5, 2, 50)).setTo(0.02);
  const cv::Mat flat = FlatPickPixels(half, 2, 0.002, 0.006, 0.0015, 0.003);
  ASSERT_EQ(flat.rows, 30);
  EXPECT_EQ(flat.at<uint8_t>(10, 10), 255);  // cell (21, 21): the box's middle
  EXPECT_EQ(flat.at<uint8_t>(5, 10), 0);     // cell (11, 21): one cell inside the box's edge
  EXPECT_EQ(flat.at<uint8_t>(15, 22), 0);    // cell (31, 45): on the ridge
  EXPECT_EQ(flat.at<uint8_t>(25, 5), 0);     // the table
  // The flat cells are the box shrunk by the cup: 2 mm cells, 6 mm radius, 3 cells each side.
  EXPECT_EQ(cv::countNonZero(flat), 7 * 7);
}

TEST(Planner, FlatPicksFallBackToTheCupsRadiusOnATopTooNarrowForTheDisc) {
  // A square nut on the table: 30 x 30 mm, 10 mm tall, a 10 x 10 mm hole, so its ring is 10 mm
  // wide: no 6 mm disc fits on it, a 4 mm one (the cup's) does, along the ring's middle.
  perception::Heightmap nut = EmptyHalf();
  nut.height(cv::Rect(15, 15, 15, 15)).setTo(0.01);
  nut.height(cv::Rect(20, 20, 5, 5)).setTo(0);
  PlannerOptions o = PlannerPreset("full");
  ASSERT_DOUBLE_EQ(o.pick_flat_radius, 0.006);
  ASSERT_DOUBLE_EQ(o.pick_flat_fallback_radius, 0.004);
  EXPECT_EQ(cv::countNonZero(FlatPickPixels(nut, 2, 0.002, o.pick_flat_radius, o.pick_flatness, o.pick_min_height)), 0);
  const cv::Mat on_ring = FlatPickMask(nut, 2, 0.002, o, cv::Mat());
  ASSERT_FALSE(on_ring.empty());
  EXPECT_GT(cv::countNonZero(on_ring), 0);
  for (int r = 0; r < on_ring.rows; ++r)
    for (int c = 0; c < on_ring.cols; ++c)
      if (on_ring.at<uint8_t>(r, c)) {
        EXPECT_GT(nut.height.at<float>(2 * r, 2 * c), 0.005) << "a pick off the ring at pixel " << r << ", " << c;
        EXPECT_GT(nut.height.at<float>(2 * r + 1, 2 * c + 1), 0.005) << "a pick off the ring at pixel " << r << ", " << c;
      }
  // A given mask is kept to its own flat pixels.
  cv::Mat left_half = cv::Mat::zeros(30, 30, CV_8UC1);
  left_half(cv::Rect(0, 0, 11, 30)).setTo(255);
  EXPECT_EQ(cv::countNonZero(FlatPickMask(nut, 2, 0.002, o, left_half) & ~left_half), 0);
  EXPECT_LT(cv::countNonZero(FlatPickMask(nut, 2, 0.002, o, left_half)), cv::countNonZero(on_ring));
  // Without the fallback the rule finds nothing and is ignored: the mask comes back as it was.
  o.pick_flat_fallback_radius = 0;
  EXPECT_TRUE(FlatPickMask(nut, 2, 0.002, o, cv::Mat()).empty());
  // Where the disc fits, the fallback is not used: the box keeps its 7 x 7 pixels of the test above.
  o.pick_flat_fallback_radius = 0.004;
  EXPECT_EQ(cv::countNonZero(FlatPickMask(HalfWithABox(), 2, 0.002, o, cv::Mat())), 7 * 7);
}

TEST(Planner, PickMaskAtKeepsTheNetworkPixelUnderACellOfTheObjectHalf) {
  const geometry::Workspace ws;
  const cv::Mat mask = PickMaskAt({101.7, ws.half_cols() + 37.2}, ws, 2);
  EXPECT_EQ(mask.rows, ws.rows() / 2);
  EXPECT_EQ(mask.cols, ws.half_cols() / 2);
  EXPECT_EQ(cv::countNonZero(mask), 1);
  EXPECT_EQ(mask.at<uint8_t>(50, 18), 255);
  EXPECT_THROW(PickMaskAt({10, 5}, ws, 2), InputError) << "the kit half";
  EXPECT_THROW(PickMaskAt({-1, ws.half_cols() + 1.0}, ws, 2), InputError);
  EXPECT_THROW(PickMaskAt({10, double(ws.cols())}, ws, 2), InputError);
}

}  // namespace
}  // namespace form2fit::planning
