#include "form2fit/planning/row_dots.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <gtest/gtest.h>

namespace form2fit::planning {
namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

RowMatrix Random(int rows, int cols, std::mt19937& gen) {
  std::normal_distribution<float> g(0.f, 1.f);
  RowMatrix m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = g(gen);
  return m;
}

/// Every (object row, kit row) dot product, in double, to compare either kernel with.
Eigen::MatrixXd Reference(const RowMatrix& a, const RowMatrix& b) { return a.cast<double>() * b.cast<double>().transpose(); }

// Sizes on and off the kernel's blocks (4 object rows, 2 kit rows, 8 floats): the planner's own
// (30 picks, 85 offsets x 16, 400 places) and ones that leave every kind of remainder.
struct Size {
  int m, n, k;
};
const std::vector<Size> kSizes = {{30, 400, 1360}, {1, 1, 1}, {4, 2, 8}, {5, 3, 9}, {7, 5, 67}, {3, 1, 16}, {13, 9, 7}};

TEST(RowDots, PortableKernelIsEigensProductExactly) {
  std::mt19937 gen(3);
  for (const Size& s : kSizes) {
    SCOPED_TRACE(::testing::Message() << s.m << " x " << s.n << " x " << s.k);
    const RowMatrix a = Random(s.m, s.k, gen), b = Random(s.n, s.k, gen);
    Eigen::MatrixXf out(s.m, s.n);
    RowDotsPortable(a.data(), s.m, b.data(), s.n, s.k, out.data());
    const Eigen::MatrixXf eigen = a * b.transpose();  // what the planner computed before the kernels
    EXPECT_EQ(out, eigen);
  }
}

TEST(RowDots, Avx2KernelGivesEveryDotProductToFloatRounding) {
  if (!RowDotsUsesAvx2()) GTEST_SKIP() << "this CPU has no AVX2 and FMA";
  std::mt19937 gen(4);
  for (const Size& s : kSizes) {
    SCOPED_TRACE(::testing::Message() << s.m << " x " << s.n << " x " << s.k);
    const RowMatrix a = Random(s.m, s.k, gen), b = Random(s.n, s.k, gen);
    Eigen::MatrixXf out = Eigen::MatrixXf::Constant(s.m, s.n, -1e30f);
    RowDotsAvx2(a.data(), s.m, b.data(), s.n, s.k, out.data());
    const Eigen::MatrixXd ref = Reference(a, b);
    // Sums of k products of unit normals: rounding grows like sqrt(k) times the float epsilon.
    const double tolerance = 1e-5 * (1 + std::sqrt(static_cast<double>(s.k)));
    for (int i = 0; i < s.m; ++i)
      for (int j = 0; j < s.n; ++j) EXPECT_NEAR(out(i, j), ref(i, j), tolerance) << "row " << i << ", kit row " << j;
  }
}

TEST(RowDots, RunsTheKernelThisCpuHas) {
  std::mt19937 gen(5);
  const RowMatrix a = Random(6, 40, gen), b = Random(3, 40, gen);
  Eigen::MatrixXf chosen(6, 3), expected(6, 3);
  RowDots(a.data(), 6, b.data(), 3, 40, chosen.data());
  if (RowDotsUsesAvx2())
    RowDotsAvx2(a.data(), 6, b.data(), 3, 40, expected.data());
  else
    RowDotsPortable(a.data(), 6, b.data(), 3, 40, expected.data());
  EXPECT_EQ(chosen, expected);
}

}  // namespace
}  // namespace form2fit::planning
