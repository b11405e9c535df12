// Tests of the Gaussian filter: kernel shape, "nearest" boundary, separability, identity cases.
#include "eval/gaussian.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

using namespace grasp::eval;

namespace {

// Direct 2-D sum with clamped ("nearest") indices, in double: the definition the filter must meet.
double brute_force(const Map& m, int r, int c, double sigma) {
  const int radius = int(4 * sigma + 0.5);
  double num = 0, den = 0;
  for (int dr = -radius; dr <= radius; ++dr)
    for (int dc = -radius; dc <= radius; ++dc) {
      const double w = std::exp(-(dr * dr + dc * dc) / (2 * sigma * sigma));
      num += w * m.at(std::clamp(r + dr, 0, m.rows - 1), std::clamp(c + dc, 0, m.cols - 1));
      den += w;
    }
  return num / den;
}

Map random_map(int rows, int cols, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  Map m(rows, cols);
  for (float& v : m.data) v = u(gen);
  return m;
}

}  // namespace

TEST(Gaussian, KernelRadiusIsTruncateTimesSigmaRoundedAndSumsToOne) {
  EXPECT_EQ(gaussian_kernel(2.0).size(), 17u);  // radius int(8.5) = 8
  EXPECT_EQ(gaussian_kernel(1.0).size(), 9u);   // radius int(4.5) = 4
  EXPECT_EQ(gaussian_kernel(0.6).size(), 5u);   // radius int(2.9) = 2
  EXPECT_EQ(gaussian_kernel(1.0, 2.0).size(), 5u);
  const auto k = gaussian_kernel(2.0);
  double sum = 0;
  for (double v : k) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(k[8 + 3] / k[8], std::exp(-9.0 / 8.0));
  for (size_t i = 0; i < k.size(); ++i) EXPECT_EQ(k[i], k[k.size() - 1 - i]);
}

TEST(Gaussian, MatchesDirectTwoDimensionalSumWithNearestBoundary) {
  const Map m = random_map(23, 31, 7);
  for (double sigma : {1.0, 2.0}) {
    const Map out = gaussian_filter(m, sigma);
    ASSERT_TRUE(out.same_shape(m));
    for (int r = 0; r < m.rows; ++r)
      for (int c = 0; c < m.cols; ++c) ASSERT_NEAR(out.at(r, c), brute_force(m, r, c, sigma), 2e-6) << r << "," << c;
  }
}

TEST(Gaussian, KernelWiderThanTheImageRepeatsEdges) {
  Map m(3, 2);
  m.data = {0, 1, 2, 3, 4, 5};
  const Map out = gaussian_filter(m, 2.0);  // radius 8 > both sides
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 2; ++c) EXPECT_NEAR(out.at(r, c), brute_force(m, r, c, 2.0), 2e-6);
}

TEST(Gaussian, ConstantStaysConstantAndZeroSigmaIsIdentity) {
  Map m(10, 12, 0.75f);
  for (float v : gaussian_filter(m, 2.0).data) EXPECT_NEAR(v, 0.75f, 1e-7);
  const Map r = random_map(5, 6, 3);
  EXPECT_EQ(gaussian_filter(r, 0.0).data, r.data);
  EXPECT_THROW(gaussian_filter(r, -1.0), grasp::Error);
}
