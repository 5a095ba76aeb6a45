#include "form2fit/eval/tsne.h"

#include <random>

#include <gtest/gtest.h>

#include "form2fit/common/error.h"

namespace form2fit::eval {
namespace {

// Three well-separated clusters in 16 dimensions stay apart in 3D: every point's nearest
// neighbour in the embedding is from its own cluster, and clusters are far apart relative to
// their spread.
TEST(Tsne, KeepsClustersApart) {
  std::mt19937 gen(2);
  std::normal_distribution<double> n(0, 1);
  const int per = 40, k = 3, D = 16;
  Eigen::MatrixXd X(per * k, D);
  std::vector<int> label;
  for (int c = 0; c < k; ++c)
    for (int i = 0; i < per; ++i) {
      for (int d = 0; d < D; ++d) X(c * per + i, d) = n(gen) + (d == c ? 12.0 : 0.0);
      label.push_back(c);
    }
  TsneOptions opt;
  opt.perplexity = 10;
  opt.iterations = 400;
  const TsneResult r = Tsne(X, opt);
  ASSERT_EQ(r.embedding.rows(), per * k);
  ASSERT_EQ(r.embedding.cols(), 3);
  int agree = 0;
  for (int i = 0; i < per * k; ++i) {
    int best = -1;
    double bd = 1e300;
    for (int j = 0; j < per * k; ++j)
      if (j != i && (r.embedding.row(i) - r.embedding.row(j)).squaredNorm() < bd) bd = (r.embedding.row(i) - r.embedding.row(j)).squaredNorm(), best = j;
    agree += label[best] == label[i];
  }
  EXPECT_EQ(agree, per * k);
  Eigen::MatrixXd centre = Eigen::MatrixXd::Zero(k, 3);
  double spread = 0;
  for (int i = 0; i < per * k; ++i) centre.row(label[i]) += r.embedding.row(i) / per;
  for (int i = 0; i < per * k; ++i) spread = std::max(spread, (r.embedding.row(i) - centre.row(label[i])).norm());
  for (int a = 0; a < k; ++a)
    for (int b = a + 1; b < k; ++b) EXPECT_GT((centre.row(a) - centre.row(b)).norm(), spread);
  EXPECT_GT(r.kl_divergence, 0);
  EXPECT_LT(r.kl_divergence, 2.0);
  // The same seed gives the same embedding.
  EXPECT_TRUE(Tsne(X, opt).embedding.isApprox(r.embedding));
}

TEST(Tsne, RefusesTooFewPointsAndNaN) {
  EXPECT_THROW(Tsne(Eigen::MatrixXd::Zero(20, 3)), InputError);  // perplexity 30 needs > 90
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(100, 2);
  X(3, 1) = std::nan("");
  EXPECT_THROW(Tsne(X), InputError);
}

TEST(ToColours, ScalesEachAxisToTheByteRange) {
  Eigen::MatrixXd e(3, 2);
  e << -1, 5, 0, 5, 1, 5;
  const Eigen::MatrixXd c = ToColours(e);
  EXPECT_DOUBLE_EQ(c(0, 0), 0);
  EXPECT_DOUBLE_EQ(c(1, 0), 127.5);
  EXPECT_DOUBLE_EQ(c(2, 0), 255);
  EXPECT_DOUBLE_EQ(c(1, 1), 127.5);  // a flat axis sits in the middle
}

}  // namespace
}  // namespace form2fit::eval
