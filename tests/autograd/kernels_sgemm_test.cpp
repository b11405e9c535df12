// sgemm (strided A, row-contiguous B and C) against a double-precision triple loop, on shapes with tails.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "autograd/kernels/sgemm.h"
#include "support/gemm_case.h"

namespace grasp::kernels {
namespace {

using Case = grasp::testing::GemmCase;

void expect_matches_naive(const Case& cs, unsigned seed) {
  SCOPED_TRACE(::testing::Message() << "M" << cs.M << " N" << cs.N << " P" << cs.P << " aT" << cs.a_transposed
                                    << " acc" << cs.accumulate);
  auto [ldb, ldc, a_i, a_p, a, b, c] = grasp::testing::random_gemm_operands(cs, seed);  // padded strides
  std::vector<float> expect = c;
  for (int i = 0; i < cs.M; ++i)
    for (int j = 0; j < cs.N; ++j) {
      double s = cs.accumulate ? c[size_t(i) * ldc + j] : 0.0;
      for (int p = 0; p < cs.P; ++p) s += double(a[i * a_i + p * a_p]) * b[size_t(p) * ldb + j];
      expect[size_t(i) * ldc + j] = float(s);
    }
  sgemm(cs.M, cs.N, cs.P, a.data(), a_i, a_p, b.data(), ldb, c.data(), ldc, cs.accumulate);
  double err = 0.0;
  for (size_t i = 0; i < c.size(); ++i) err = std::max(err, std::abs(double(c[i]) - expect[i]));
  EXPECT_LE(err, 1e-5 * std::max(1, cs.P)) << "max abs error";
}

TEST(Sgemm, MatchesNaiveOnTailsAndStrides) {
  unsigned seed = 1;
  for (int M : {1, 3, 8, 13, 33})
    for (int N : {1, 15, 16, 17, 47, 48, 49, 100})
      for (int P : {1, 7, 128, 129, 300}) {
        expect_matches_naive({M, N, P, false, false}, seed++);
        expect_matches_naive({M, N, P, true, true}, seed++);
      }
}

TEST(Sgemm, ZeroDepthOverwritesOrKeeps) {
  std::vector<float> c(6, 2.0f);
  sgemm(2, 3, 0, nullptr, 1, 1, nullptr, 3, c.data(), 3, true);
  EXPECT_EQ(c[4], 2.0f);
  sgemm(2, 3, 0, nullptr, 1, 1, nullptr, 3, c.data(), 3, false);
  EXPECT_EQ(c[4], 0.0f);
}

}  // namespace
}  // namespace grasp::kernels
