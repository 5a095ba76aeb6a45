#include "form2fit/eval/tsne.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/common/random.h"

namespace form2fit::eval {
namespace {

// Row i of the conditional affinities p_{j|i} with a Gaussian whose width gives the perplexity:
// binary search on the precision beta for entropy log(perplexity).
void ConditionalRow(const Eigen::VectorXd& d2, int i, double perplexity, Eigen::VectorXd& p) {
  const int n = static_cast<int>(d2.size());
  const double target = std::log(perplexity);
  double beta = 1, lo = 0, hi = std::numeric_limits<double>::infinity();
  // Distances relative to the nearest neighbour keep exp() in range.
  double dmin = std::numeric_limits<double>::infinity();
  for (int j = 0; j < n; ++j)
    if (j != i) dmin = std::min(dmin, d2[j]);
  for (int it = 0; it < 100; ++it) {
    double sum = 0, sum_dp = 0;
    for (int j = 0; j < n; ++j) {
      p[j] = j == i ? 0.0 : std::exp(-beta * (d2[j] - dmin));
      sum += p[j];
      sum_dp += (d2[j] - dmin) * p[j];
    }
    const double entropy = std::log(sum) + beta * sum_dp / sum;
    p /= sum;
    if (std::abs(entropy - target) < 1e-5) break;
    if (entropy > target) {
      lo = beta;
      beta = std::isinf(hi) ? beta * 2 : (beta + hi) / 2;
    } else {
      hi = beta;
      beta = (beta + lo) / 2;
    }
  }
}

// Student-t kernel of the embedding: w_ij = 1 / (1 + |y_i - y_j|^2), zero diagonal; returns sum w.
double StudentKernel(const Eigen::MatrixXd& Y, Eigen::MatrixXd& W) {
  const Eigen::VectorXd ysq = Y.rowwise().squaredNorm();
  W = (-2.0 * Y * Y.transpose()).colwise() + ysq;
  W.rowwise() += ysq.transpose();
  W = (1.0 + W.array()).inverse().matrix();
  W.diagonal().setZero();
  return W.sum();
}

}  // namespace

TsneResult Tsne(const Eigen::MatrixXd& X, const TsneOptions& opt) {
  const int n = static_cast<int>(X.rows());
  if (!X.allFinite()) throw InputError("t-SNE: the points must be finite");
  if (opt.perplexity <= 0 || n <= 3 * opt.perplexity)
    throw InputError(fmt::format("t-SNE: {} points are too few for perplexity {} (need more than 3 x perplexity)", n, opt.perplexity));
  if (opt.dims < 1 || opt.iterations < 1) throw InputError("t-SNE: dims and iterations must be >= 1");

  // Input affinities, symmetrised and normalised.
  const Eigen::VectorXd sq = X.rowwise().squaredNorm();
  Eigen::MatrixXd D2 = (-2.0 * X * X.transpose()).colwise() + sq;
  D2.rowwise() += sq.transpose();
  D2 = D2.cwiseMax(0.0);
  Eigen::MatrixXd P(n, n);
  Eigen::VectorXd row(n);
  for (int i = 0; i < n; ++i) {
    ConditionalRow(D2.row(i).transpose(), i, opt.perplexity, row);
    P.row(i) = row.transpose();
  }
  P = (P + P.transpose()).eval() / (2.0 * n);
  P = P.cwiseMax(1e-12);
  P.diagonal().setZero();

  Rng rng = MakeRng(opt.seed, 0x75E);
  Eigen::MatrixXd Y(n, opt.dims);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < opt.dims; ++d) Y(i, d) = Gaussian(rng, 1e-4);
  Eigen::MatrixXd velocity = Eigen::MatrixXd::Zero(n, opt.dims), gains = Eigen::MatrixXd::Ones(n, opt.dims);
  Eigen::MatrixXd W(n, n), G(n, opt.dims);
  for (int it = 0; it < opt.iterations; ++it) {
    const bool early = it < opt.exaggeration_iterations;
    const double exaggeration = early ? opt.exaggeration : 1.0, momentum = early ? 0.5 : 0.8;
    // q_ij = w_ij / sum w.
    const double wsum = StudentKernel(Y, W);
    // dC/dy_i = 4 sum_j (p_ij - q_ij) w_ij (y_i - y_j) = 4 (diag(M 1) - M) Y with M = (P - Q) o W.
    const Eigen::MatrixXd M = ((exaggeration * P).array() - W.array() / wsum).matrix().cwiseProduct(W);
    G = 4.0 * (M.rowwise().sum().asDiagonal() * Y - M * Y);
    // Delta-bar-delta gains, momentum.
    for (int i = 0; i < n; ++i)
      for (int d = 0; d < opt.dims; ++d) {
        const bool same_sign = (G(i, d) > 0) == (velocity(i, d) > 0);
        gains(i, d) = std::max(0.01, same_sign ? gains(i, d) * 0.8 : gains(i, d) + 0.2);
      }
    velocity = momentum * velocity - opt.learning_rate * gains.cwiseProduct(G);
    Y += velocity;
    Y.rowwise() -= Y.colwise().mean();
  }
  TsneResult out;
  out.embedding = Y;
  const double wsum = StudentKernel(Y, W);
  double kl = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (i != j) kl += P(i, j) * std::log(P(i, j) / std::max(W(i, j) / wsum, 1e-300));
  out.kl_divergence = kl;
  return out;
}

SubsetEmbedding EmbedThroughSubset(const Eigen::MatrixXd& points, int max_points, TsneOptions options, std::mt19937_64& rng) {
  const int n = static_cast<int>(points.rows());
  std::vector<int> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  const int m = std::min(n, max_points);
  order.resize(static_cast<size_t>(m));
  Eigen::MatrixXd X(m, points.cols());
  for (int i = 0; i < m; ++i) X.row(i) = points.row(order[static_cast<size_t>(i)]);
  options.perplexity = std::min(options.perplexity, (m - 1) / 3.0);
  SubsetEmbedding out;
  out.tsne = Tsne(X, options);
  const Eigen::VectorXd xsq = X.rowwise().squaredNorm();
  out.nearest.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    Eigen::Index j;
    (xsq - 2.0 * X * points.row(i).transpose()).minCoeff(&j);
    out.nearest[static_cast<size_t>(i)] = static_cast<int>(j);
  }
  return out;
}

Eigen::MatrixXd ToColours(const Eigen::MatrixXd& e) {
  Eigen::MatrixXd c(e.rows(), e.cols());
  for (Eigen::Index d = 0; d < e.cols(); ++d) {
    const double lo = e.col(d).minCoeff(), hi = e.col(d).maxCoeff();
    if (hi > lo)
      c.col(d) = ((e.col(d).array() - lo) * (255.0 / (hi - lo))).matrix();
    else
      c.col(d).setConstant(127.5);
  }
  return c;
}

}  // namespace form2fit::eval
