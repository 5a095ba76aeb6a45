#pragma once
/// The planner's one large product: every object row against every kit row, both stored along
/// the descriptor (row-major), as dot products. On a CPU with AVX2 and FMA (checked once at run
/// time) a kernel built for them runs, about twice the rate of Eigen's product for the baseline
/// x86-64 the project is compiled for; elsewhere Eigen's product. The two sum in different orders,
/// so they agree to float rounding, not bit for bit.

namespace form2fit::planning {

/// True when this CPU has AVX2 and FMA, so RowDots runs RowDotsAvx2.
bool RowDotsUsesAvx2();

/// out (m x n, column-major: out[i + j m]) = a (m x k, row-major) times b (n x k, row-major)
/// transposed: out[i + j m] = sum_t a[i k + t] b[j k + t].
void RowDots(const float* a, int m, const float* b, int n, int k, float* out);

/// The two kernels RowDots chooses from, for tests. RowDotsAvx2 needs AVX2 and FMA.
void RowDotsPortable(const float* a, int m, const float* b, int n, int k, float* out);
void RowDotsAvx2(const float* a, int m, const float* b, int n, int k, float* out);

}  // namespace form2fit::planning
