// Tests of the chunked float sums (batch norm's statistics, bias gradients) against long-double sums.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "autograd/kernels/chunked_sum.h"

using namespace grasp::kernels;

namespace {
std::vector<float> values(int64_t n, float offset, uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<float> d(offset, 1.f);
  std::vector<float> v(static_cast<size_t>(n));
  for (float& x : v) x = d(gen);
  return v;
}
}  // namespace

TEST(ChunkedSum, MatchesLongDoubleSumsAtEveryTailLength) {
  for (int64_t n : {0, 1, 15, 16, 255, 256, 257, 511, 4099, 200704}) {
    const std::vector<float> x = values(n, 3.f, 1 + n), g = values(n, -0.5f, 2 + n);
    const float mu = 2.75f, is = 1.25f;
    // the sums, and the sums of the terms' magnitudes (the scale of a float sum's rounding error)
    long double s = 0, sq = 0, sg = 0, sgx = 0, as = 0, ag = 0, agx = 0;
    for (int64_t k = 0; k < n; ++k) {
      const long double d = static_cast<long double>(x[k]) - mu, gx = g[k] * (d * is);
      s += x[k], as += std::fabs(x[k]);
      sq += d * d;
      sg += g[k], ag += std::fabs(g[k]);
      sgx += gx, agx += std::fabs(gx);
    }
    // 16 values per float lane per chunk: error within 16 float ulps of the magnitude sum.
    const double ulps = 16 * 6e-8;
    EXPECT_NEAR(chunked_sum(x.data(), n), static_cast<double>(s), ulps * as + 1e-12) << n;
    EXPECT_NEAR(chunked_squared_deviation(x.data(), n, mu), static_cast<double>(sq), ulps * sq + 1e-12) << n;
    const auto [a, b] = chunked_sum_and_centred_dot(g.data(), x.data(), n, mu, is);
    EXPECT_NEAR(a, static_cast<double>(sg), ulps * ag + 1e-12) << n;
    EXPECT_NEAR(b, static_cast<double>(sgx), ulps * agx + 1e-12) << n;
  }
}

// A run whose mean dwarfs its spread: the chunk totals go to double, so a long sum stays exact where
// one float accumulator stops counting at 2^24.
TEST(ChunkedSum, LongRunsKeepDoublePrecisionAcrossChunks) {
  const int64_t n = 1 << 24;
  std::vector<float> ones(static_cast<size_t>(n) + 3, 1.f);
  EXPECT_EQ(chunked_sum(ones.data(), n + 3), static_cast<double>(n + 3));
}
