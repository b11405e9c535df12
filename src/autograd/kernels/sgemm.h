// Single-precision GEMM on strided operands for the conv kernels (AVX-512 register-blocked microkernel).
#pragma once
#include <cstddef>

namespace grasp::kernels {

// C[i][j] (+)= sum_p A(i, p) * B[p][j] for i < M, j < N, p < P, where A(i, p) = a[i * a_i + p * a_p]
// (any strides: each element is broadcast), B's row p starts at b + p * ldb and C's row i at
// c + i * ldc (both contiguous along j). accumulate=false overwrites C. Single-threaded: callers
// parallelize over independent tiles. No packing: B rows are read in strips of 48 columns that
// stay in L1 across all rows of A.
void sgemm(int M, int N, int P, const float* a, ptrdiff_t a_i, ptrdiff_t a_p, const float* b, ptrdiff_t ldb,
           float* c, ptrdiff_t ldc, bool accumulate);

}  // namespace grasp::kernels
