#include "form2fit/planning/row_dots.h"

#include <algorithm>

#include <Eigen/Core>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define FORM2FIT_ROW_DOTS_X86 1
#endif

namespace form2fit::planning {

namespace {

using ConstRowMap = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;

}  // namespace

void RowDotsPortable(const float* a, int m, const float* b, int n, int k, float* out) {
  Eigen::Map<Eigen::MatrixXf> result(out, m, n);
  result.noalias() = ConstRowMap(a, m, k) * ConstRowMap(b, n, k).transpose();
}

#ifdef FORM2FIT_ROW_DOTS_X86

namespace {

__attribute__((target("avx2,fma"))) inline float HorizontalSum(__m256 v) {
  const __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 h = _mm_add_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_add_ss(h, _mm_shuffle_ps(h, h, 1)));
}

/// Floats of each row per pass: the object rows' slice (30 picks: 15 KB) stays in the 32 KB L1
/// data cache while every kit row's slice streams past it.
constexpr int kSlice = 128;

/// The dot product of a and b over [t0, t1) (whole lanes of 8, then one by one).
__attribute__((target("avx2,fma"))) inline float Dot(const float* a, const float* b, int t0, int t1) {
  __m256 acc = _mm256_setzero_ps();
  int t = t0;
  for (; t + 8 <= t1; t += 8) acc = _mm256_fmadd_ps(_mm256_loadu_ps(a + t), _mm256_loadu_ps(b + t), acc);
  float s = HorizontalSum(acc);
  for (; t < t1; ++t) s += a[t] * b[t];
  return s;
}

/// Eight floats of one object row (at a) times those of three kit rows, added to its three
/// accumulators.
__attribute__((target("avx2,fma"))) inline void Row3(const float* a, __m256 x0, __m256 x1, __m256 x2, __m256& c0, __m256& c1, __m256& c2) {
  const __m256 y = _mm256_loadu_ps(a);
  c0 = _mm256_fmadd_ps(y, x0, c0);
  c1 = _mm256_fmadd_ps(y, x1, c1);
  c2 = _mm256_fmadd_ps(y, x2, c2);
}

/// Rows a, a + k, a + 2k, a + 3k against rows b, b + k and b + 2k over [t0, t1): twelve
/// accumulators and seven loads per 8 floats, within the 16 vector registers; added to
/// out[i + j m].
__attribute__((target("avx2,fma"))) inline void Block4x3(const float* a, const float* b, int k, int t0, int t1, int m, float* out) {
  const long K = k;
  const float *a0 = a, *a1 = a + K, *a2 = a + 2 * K, *a3 = a + 3 * K;
  const float *b0 = b, *b1 = b + K, *b2 = b + 2 * K;
  __m256 c00 = _mm256_setzero_ps(), c01 = c00, c02 = c00, c10 = c00, c11 = c00, c12 = c00, c20 = c00, c21 = c00, c22 = c00,
         c30 = c00, c31 = c00, c32 = c00;
  int t = t0;
  for (; t + 8 <= t1; t += 8) {
    const __m256 x0 = _mm256_loadu_ps(b0 + t), x1 = _mm256_loadu_ps(b1 + t), x2 = _mm256_loadu_ps(b2 + t);
    Row3(a0 + t, x0, x1, x2, c00, c01, c02);
    Row3(a1 + t, x0, x1, x2, c10, c11, c12);
    Row3(a2 + t, x0, x1, x2, c20, c21, c22);
    Row3(a3 + t, x0, x1, x2, c30, c31, c32);
  }
  const float* rows[4] = {a0, a1, a2, a3};
  const float* cols[3] = {b0, b1, b2};
  const __m256 sums[4][3] = {{c00, c01, c02}, {c10, c11, c12}, {c20, c21, c22}, {c30, c31, c32}};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j) {
      float s = HorizontalSum(sums[i][j]);
      for (int u = t; u < t1; ++u) s += rows[i][u] * cols[j][u];
      out[i + static_cast<long>(j) * m] += s;
    }
}

}  // namespace

__attribute__((target("avx2,fma"))) void RowDotsAvx2(const float* a, int m, const float* b, int n, int k, float* out) {
  std::fill(out, out + static_cast<long>(m) * n, 0.f);
  // Slice by slice of the rows: three kit rows against every object row, four at a time
  // (Block4x3), the object rows and kit rows left over one dot product each.
  for (int t0 = 0; t0 < k; t0 += kSlice) {
    const int t1 = std::min(k, t0 + kSlice);
    int j = 0;
    for (; j + 3 <= n; j += 3) {
      const float* bj = b + static_cast<long>(j) * k;
      float* oj = out + static_cast<long>(j) * m;
      int i = 0;
      for (; i + 4 <= m; i += 4) Block4x3(a + static_cast<long>(i) * k, bj, k, t0, t1, m, oj + i);
      for (; i < m; ++i)
        for (int c = 0; c < 3; ++c) oj[i + static_cast<long>(c) * m] += Dot(a + static_cast<long>(i) * k, bj + static_cast<long>(c) * k, t0, t1);
    }
    for (; j < n; ++j)
      for (int i = 0; i < m; ++i) out[i + static_cast<long>(j) * m] += Dot(a + static_cast<long>(i) * k, b + static_cast<long>(j) * k, t0, t1);
  }
}

bool RowDotsUsesAvx2() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}

#else

void RowDotsAvx2(const float* a, int m, const float* b, int n, int k, float* out) { RowDotsPortable(a, m, b, n, k, out); }
bool RowDotsUsesAvx2() { return false; }

#endif

void RowDots(const float* a, int m, const float* b, int n, int k, float* out) {
  if (RowDotsUsesAvx2())
    RowDotsAvx2(a, m, b, n, k, out);
  else
    RowDotsPortable(a, m, b, n, k, out);
}

}  // namespace form2fit::planning
